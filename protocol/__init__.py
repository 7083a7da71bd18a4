"""The authenticated MAS-RCS link: messages, codec, authentication, sans-IO link, adapters.

Importing this package imports nothing else; pick the module you need (docs/protocol.md):
``protocol.link`` (the sans-IO state machine), ``protocol.messages``, ``protocol.udp`` (asyncio),
``protocol.faults`` / ``protocol.virtualnet`` (simulation), ``protocol.keys`` (key files).
"""
