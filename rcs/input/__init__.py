"""Operator input: evdev joystick (pure logic + lazy adapter), keyboard, and scripted operator."""
