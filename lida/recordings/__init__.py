"""Everything that reads a recording: the reader, summaries, exports (CSV, MCAP JSON, Foxglove),
the 3D scene and its rendering, replay of modules against it, and the cognitive cycle's timing."""
