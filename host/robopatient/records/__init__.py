"""What both modes keep and what the kiosk shares with its users' systems, below both engines:
the trainee index built from the exam folders, the xAPI outbox to a learning record store, and
the Lab Streaming Layer outlets.

The study (`session`) and the teaching mode (`teaching`) use these and never import each other.
"""
