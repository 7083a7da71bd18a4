"""Byte-exact device emulators on pseudo-terminals, for tests and loopback mode.

They run in the asyncio event loop (the pty master is serviced with ``loop.add_reader``), so a
test, or the MAS in loopback mode, drives them and the real drivers from one loop.
"""
