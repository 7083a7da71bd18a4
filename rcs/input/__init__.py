"""Operator input: evdev joystick, keyboard, and scripted operator (headless runs)."""
