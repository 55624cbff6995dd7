"""The door-opening showcase: the paper's mobile manipulator opens a door in MuJoCo, run
from the verified spec ``examples/door_opening.dca`` by the DCA runtime.

* :mod:`examples.door.control` — CasADi kinematics, the redundancy-resolution QP, the
  compliant (admittance) law and the door model;
* :mod:`examples.door.perception` — image-based handle detection (colour segmentation);
* :mod:`examples.door.world` — the simulated hardware the controllers talk to;
* :mod:`examples.door.controllers` — one class per controller type of the spec (the shared
  base, tuning and velocity commands in :mod:`examples.door.base`, the motions before the
  pull — visual servo, approach, press — in :mod:`examples.door.motion`);
* :mod:`examples.door.safety` — the monitors, the retry budget, the deadline and the safe stop;
* :mod:`examples.door.task` / :mod:`examples.door.loop` — task (success, termination,
  randomised set-up) and loop (rates, clock) apart, dm_control style;
* :mod:`examples.door.report` — metrics, plots, timeline, GIF; :func:`run_demo`.
"""
