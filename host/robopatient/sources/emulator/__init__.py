"""The board emulator: the board's behaviour on the wire with no hardware (the demo and the tests).

board_model   the board as a byte-level model of firmware/PROTOCOL.md (HX711 cells, faults)
profiles      what the "hand" does: force over time and where it presses
source        the model in process, behind the Source interface (`open_source(config, "emulator")`)
cli_emulate   `robopatient emulate`: the model on a pseudo-terminal, for hosts that open a port
"""
