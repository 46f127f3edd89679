"""The recorder: the process that writes the mind's traffic into MCAP (`recorder.main`), and its writer.

Reading recordings back (summaries, exports, replay, rendering) is `lida.recordings`' job.
"""
