"""Tools that look at a running mind without being part of it: `lida top` and the Foxglove bridge."""
