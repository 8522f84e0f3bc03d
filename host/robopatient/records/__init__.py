"""What both modes keep, below both engines: crash-safe folders, atomic and durable writers, the
sample files, the event feed and the event log, folder locks, the learned-mapping files.

The study (`session`) and the teaching mode (`teaching`) write their folders with these and never
import each other; nothing here knows a trial or an exam.
"""
