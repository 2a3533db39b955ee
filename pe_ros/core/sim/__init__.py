"""The simulation: scenario data, the fleet, decisions and the one closed loop.

* :mod:`.scenario` - frozen problem data of a run; it carries its built flow and domain.
* :mod:`.fleet` - the simulated vehicles (:class:`Fleet`, :class:`FleetSnapshot`, capture).
* :mod:`.decision` - what every planner returns (:class:`Decision`, :class:`Role`).
* :mod:`.closed_loop` - :func:`simulate`: fleet + planners + events, offline; a lockstep
  live run performs the same sequence.
* :mod:`.pacing` - when a live fleet steps (start-up, real-time factor, lockstep).
"""
