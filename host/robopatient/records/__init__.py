"""What both modes keep, below both engines: crash-safe folders, atomic and durable writers, the
sample files, the event feed and the event log, folder locks, the learned-mapping files; and what
the kiosk shares with its users' systems: the trainee index built from the exam folders, the xAPI
outbox to a learning record store, and the Lab Streaming Layer outlets.

The study (`session`) and the teaching mode (`teaching`) use these and never import each other;
nothing here imports either engine.
"""
