"""Plants: what the loop actuates and what it reports (runner.Loop; docs/architecture.md).

A plant has one small interface:
  encoders() -> np.ndarray    what its sensors read now (latched with each exposure);
  camera_pose() -> 4x4        wMc of a camera it carries (truth: for rendering, never for control);
  command(u | None)           the command that has reached it (None: hold still);
  advance(dt)                 its state over one physics step under the active command.
fulcrum.py: the 4-DOF holder with its drives and limits (joint rates in, joint positions out).
free_camera.py: a free-flying camera (camera twist in, its own odometry out).
endoscope.py: the cable-driven flexible endoscope (motor setpoints in, motor encoders out).
"""
