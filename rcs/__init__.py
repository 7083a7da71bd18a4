"""RCS: the operator's daemon (supervisor, haptics, joystick input, console)."""
