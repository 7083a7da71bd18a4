"""The MAS daemon (``mas run``): thin asyncio adapters around the sans-IO :class:`mas.core.MasCore`.

Data flow, one module each:

    udp.py        datagrams <-> core.receive_datagram / core.link.datagrams_to_send, link timers
    scheduler.py  the sensing cycle on absolute deadlines k * T_s (lateness measured)
    sensors.py    camera + inclinometer -> SensorInputs, sensor-loss watchdog
    motors.py     core.motor_output -> kinematics -> the motor driver, readback, latency
    stall.py      event-loop stall monitor (a thread watching the loop's heartbeat)
    budget.py     eq 1 (T_s > T_a + 2 T_d) checked every cycle (pure)
    notify.py     systemd READY / WATCHDOG / STATUS / STOPPING
    recording.py  MCAP channels mas/cycle, mas/line, mas/imu
    report.py     the --report JSON (pure)
    loopback.py   --sim: the simulated world in real time behind real drivers on ptys
    daemon.py     the composition root: builds everything, runs, shuts down safely

This package's ``__init__`` imports nothing: ``mas.config`` imports ``mas.daemon.config``.
"""
