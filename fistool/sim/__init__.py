"""The MuJoCo bench: the simulator model built from the robot model (``mjcf``), worlds with
belts and boards (``world``), scenario files (``scenario``; their ``[sim]`` physics in ``params``), their schedules (``schedules``),
pushes and the leash (``disturbance``), steps from contact flags (``contacts``), the declared
per-tick record (``record``) and the run loop that hands each tick to a sink (``runner``)."""
