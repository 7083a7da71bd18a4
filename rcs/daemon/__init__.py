"""The RCS daemon: asyncio adapters and the composition root around the sans-IO RcsCore.

Pure pieces (no I/O, listed in tests/test_import_boundary.py): ``status`` (alarms, the eq 1
timing budget, the envelope's interventions), ``accounting`` (restricted_s / stopped_s from the
RCS's own decisions), ``cycle_record`` (the ``rcs/cycle`` recording message and its conversion
to a sim.record.RunRecord) and ``demo_report`` (the loopback demo's report). Adapters:
``endpoint`` (UDP), ``operator`` (scripted, keyboard, joystick), ``haptics_out`` (forces and the
link-loss cue), ``child`` (the MAS child process of ``rcs demo``) and ``app`` (one run).
"""
