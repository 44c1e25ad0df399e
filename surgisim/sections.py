"""The scenario tables several tasks share (one frozen dataclass per TOML table), and Task, what a
task module registers (surgisim/tasks/). A task's own tables live in its module.

Units are in the key names where they are not SI: *_deg degrees, *_px pixels, *_hz hertz.
"""
import math
from dataclasses import dataclass

from surgisim.fields import choice, image, integer, names, num, path, rows, vector


@dataclass(frozen=True)
class Holder:
    """A fulcrum holder: its URDF, the trocar's pose in the world, the start joints, its drives
    and encoders."""

    urdf: str = path("robots/laparoscope_holder.urdf")
    trocar_xyz: tuple = vector([0.0, 0.0, 0.16], n=3)
    trocar_rpy_deg: tuple = vector([180.0, 0.0, 0.0], n=3)
    q0: tuple = vector([0.0, 0.0, 0.07, 0.0], n=4)  # trocar_pitch rad, trocar_yaw rad, insertion m, roll rad
    time_constant_s: float = num(0.0, lo=0.0)      # the drives' velocity response (0: ideal)
    # the drives' model: "lag" (first order, time_constant_s) or "velocity_loop": each axis behind
    # computed torque, a PI velocity loop of gain 1 / time_constant_s and integral time
    # integral_time_s (0: P alone), the true inertia inertia_ratio times the modelled one, viscous
    # (1/s) and Coulomb (units/s^2) friction over the inertia (kinematics/axes.py)
    drive: str = choice("lag", "lag", "velocity_loop")
    integral_time_s: float = num(0.0, lo=0.0)
    inertia_ratio: float = num(1.0, lo=0.0, lo_open=True)
    viscous_friction: float = num(0.0, lo=0.0)
    coulomb_friction: float = num(0.0, lo=0.0)
    accel_limit: tuple = vector([], n=4, lo=0.0)   # per joint, rad/s^2 or m/s^2; empty: unlimited
    velocity_limit: tuple = vector([], n=4, lo=1e-9)  # per joint, rad/s or m/s; empty: the URDF's
    # per joint, rad or m: the encoders read the joints rounded to this (0: exact); by default a
    # 19-bit absolute encoder on each rotation, 1 um on the insertion
    encoder_resolution: tuple = vector([2 * math.pi / 2**19, 2 * math.pi / 2**19, 1e-6, 2 * math.pi / 2**19], n=4, lo=0.0)
    # the reading's noise before the rounding, in counts (standard deviation): a still joint reads
    # one count off 5% of the time mid-count, half the time at a count's edge
    encoder_noise_counts: float = num(0.25, lo=0.0)


@dataclass(frozen=True)
class Robot(Holder):
    """The laparoscope holder; the camera rides on it (eye-in-hand)."""

    camera_frame: str = choice("camera_0deg")


@dataclass(frozen=True)
class Instrument(Holder):
    """The laser-pointing instrument on its holder (its LEDs where its URDF puts them)."""

    urdf: str = path("robots/laser_instrument.urdf")


@dataclass(frozen=True)
class Camera:
    # A focal length of at most 1e6 px: from about 1e9 px the tiny renderer's raster coordinates
    # overflow and a frame never finishes rendering.
    fx: float = num(280.0, lo=0.0, lo_open=True, hi=1e6)
    fy: float = num(280.0, lo=0.0, lo_open=True, hi=1e6)
    cx: float = num(159.5)
    cy: float = num(119.5)
    width: int = integer(320, lo=16, hi=4096)
    height: int = integer(240, lo=16, hi=4096)
    near_m: float = num(0.005, lo=0.0, lo_open=True)
    far_m: float = num(0.5, lo=0.0, lo_open=True)
    rate_hz: float = num(50.0, lo=0.0, lo_open=True)
    latency_s: float = num(0.02, lo=0.0)
    noise_std: float = num(2.0, lo=0.0)  # grey levels, Gaussian, per pixel
    # the sensor integrates the scene from each camera step for exposure_s (0: an instant), as the
    # mean of blur_samples renders spread over it (1: one render at its start, no motion blur);
    # a rolling shutter starts each row's exposure readout_s r / height after the top row's
    # (0: a global shutter), rendered in readout_bands bands of rows
    exposure_s: float = num(0.0, lo=0.0)
    blur_samples: int = integer(1, lo=1, hi=64)
    readout_s: float = num(0.0, lo=0.0)
    readout_bands: int = integer(16, lo=1, hi=4096)
    renderer: str = choice("auto", "auto", "gl", "tiny")  # world/scene.py; auto: gl where EGL works
    # where gl draws: in the loop's process, or in a process of its own beside the loop (another
    # core; the same images: world/render_process.py); tiny draws in the loop's process
    render_process: str = choice("loop", "loop", "own")


@dataclass(frozen=True)
class FixedCamera(Camera):
    """A laparoscope held still, looking from eye_m at target_m (image up = world +y side)."""

    eye_m: tuple = vector([0.0, -0.05, 0.13], n=3)
    target_m: tuple = vector([0.0, 0.0, 0.035], n=3)


@dataclass(frozen=True)
class BarePhantom:
    """The organ in its cavity."""

    organ_mesh: str = path("phantoms/liver.obj")
    organ_texture: str = image("phantoms/liver_texture.png")
    cavity_mesh: str = path("phantoms/cavity.obj")
    cavity_texture: str = image("phantoms/cavity_texture.png")
    position_m: tuple = vector([0.0, 0.0, 0.0], n=3)
    yaw_deg: float = num(0.0)


@dataclass(frozen=True)
class Phantom(BarePhantom):
    """The organ in its cavity, with distractors on the tissue."""

    highlights: tuple = rows([], width=3)  # specular streaks: [x_m, y_m, heading_deg] each
    highlight_size_m: tuple = vector([0.008, 0.0012], n=2, lo=0.0)
    bright_patches: tuple = rows([], width=3)  # static bright round patches: [x_m, y_m, radius_m]
    flashers: tuple = rows([], width=3)        # lights blinking on their own: [x_m, y_m, frequency_hz]


@dataclass(frozen=True)
class OrganMotion:
    """Physiological motion of the organ (world/motion.py), in the phantom frame (x left-right,
    y cranio-caudal, z up). A rate of 0 leaves that motion out. The motion fades in over ramp_s
    from start_s (the organ is still before: the interaction matrix is estimated beforehand).
    rate_step: a relative step of the heart rate (breathing rate if no heart) at rate_step_s.
    The variabilities are relative standard deviations, cycle to cycle; the defaults describe a
    ventilated, anaesthetised patient (world/motion.py, docs/physiology.md). profile: a CSV
    trace (t,x,y,z[,rx,ry,rz]) replayed and looped on top ("": none)."""

    breathing_hz: float = num(0.0, lo=0.0)
    breathing_pp_m: float = num(0.012, lo=0.0)
    breathing_n: int = integer(2, lo=1, hi=6)
    breathing_direction: tuple = vector([0.1, 1.0, 0.3], n=3)
    breathing_rotation_deg: float = num(2.0)
    breathing_depth_variability: float = num(0.05, lo=0.0, hi=0.39)
    breathing_period_variability: float = num(0.01, lo=0.0, hi=0.3)
    heart_hz: float = num(0.0, lo=0.0)
    heart_pp_m: tuple = vector([0.005, 0.005, 0.010], n=3, lo=0.0)
    heart_systole_s: float = num(0.30, lo=0.1, hi=0.5)          # at RR = 1 s, scaling with sqrt(RR)
    heart_rr_variability: float = num(0.015, lo=0.0, hi=0.3)
    heart_rsa: float = num(0.01, lo=0.0, hi=0.2)                 # respiratory sinus arrhythmia
    heart_amplitude_variability: float = num(0.03, lo=0.0, hi=0.39)
    rate_drift: float = num(0.02, lo=0.0, hi=0.3)
    early_beat_probability: float = num(0.0, lo=0.0, hi=1.0)
    rate_step: float = num(0.0, lo=-0.5, hi=0.5)
    rate_step_s: float = num(0.0, lo=0.0)
    profile: str = path("")
    centre_m: tuple = vector([0.0, 0.0, 0.02], n=3)    # rotation centre, phantom frame
    start_s: float = num(0.0, lo=0.0)
    ramp_s: float = num(0.0, lo=0.0)


@dataclass(frozen=True)
class Calibration:
    """What the controllers believe, apart from the truth (surgisim/calibration.py): the size of
    each calibration error, its direction drawn per seed; scale multiplies them all (0: the
    truth itself); signs fixes the scalar errors' signs ("plus": every belief over the truth,
    "minus": under) instead of drawing them. The defaults are the errors a laboratory's
    calibration leaves (docs/calibration.md)."""

    scale: float = num(1.0, lo=0.0)
    signs: str = choice("drawn", "drawn", "plus", "minus")
    focal_error: float = num(0.015, lo=0.0, hi=0.5)       # relative, fx and fy together
    principal_point_error_px: float = num(1.5, lo=0.0)
    registration_error_m: float = num(0.001, lo=0.0)      # the camera's registration to the robot
    registration_error_deg: float = num(0.5, lo=0.0, hi=30.0)
    trocar_error_m: float = num(0.002, lo=0.0)            # the holder's base (the trocar frame)
    trocar_error_deg: float = num(0.5, lo=0.0, hi=30.0)
    delay_error_periods: int = integer(1, lo=0, hi=10)    # the compute delay, in control periods
    lag_error: float = num(0.1, lo=0.0, hi=0.9)           # relative, the drives' time constant
    led_error_m: float = num(0.0002, lo=0.0)              # each LED's place along the shaft
    backlash_error: float = num(0.1, lo=0.0, hi=0.9)      # relative, the transmission's backlash
    tool_length_error_m: float = num(0.0005, lo=0.0)      # the instrument's tip along its shaft (a fixed camera's tasks)
    timestamp_jitter_s: float = num(0.0001, lo=0.0, hi=1.0)  # each frame's stamp error, standard deviation


@dataclass(frozen=True)
class Gpc:
    """Generalized predictive control (control/gpc.py), the law of controller.mode "gpc": its
    prediction horizon beyond the compute delay (s; 0: twice the time the feedback gain's loop
    takes to answer a step, delay + lag + 1 / gain), its control horizon (periods; 0, or more
    than the prediction horizon's: the prediction horizon's) and its weight on the commands' departure
    from the target's rate (s^2; 0: the weight whose loop answers a step as fast as the feedback
    gain's)."""

    horizon_s: float = num(0.0, lo=0.0)
    control_horizon: int = integer(0, lo=0)
    weight: float = num(0.0, lo=0.0)


@dataclass(frozen=True)
class Timing:
    rate_hz: float = num(50.0, lo=0.0, lo_open=True)
    compute_delay_s: float = num(0.0, lo=0.0)


@dataclass(frozen=True)
class Run:
    """The run: its length, physics step, seed, the recording's image rate, and observers of the
    user's own (parts.py: "package.module:Class" each, built with no arguments; the names in their
    class attribute METRICS join the task's, for [expect] too)."""

    duration_s: float = num(5.0, lo=0.0, lo_open=True)
    physics_dt_s: float = num(0.002, lo=1e-5, hi=0.1)
    seed: int = integer(0, lo=0)
    record_image_hz: float = num(25.0, lo=0.0, lo_open=True)
    observers: tuple = names([])


@dataclass(frozen=True)
class Faults:
    """Faults injected into the loop (surgisim/faults.py), drawn from run.seed. Each kind happens at
    a rate (a probability per frame, per encoder reading or per control step) and in scheduled
    intervals (*_at: [[start_s, duration_s], ...], simulated time). A frame is dropped (never
    delivered), frozen (delivered with the previous frame's image: a stale buffer), hit by glare (a
    saturated disc of glare_radius_px) or by a noise burst (Gaussian, noise_burst_std grey levels);
    an encoder reading is off by encoder_spike (rad or m) on one joint; the drives run at
    stall_speed of their speed (0: stalled); the task's lights (laser, LEDs) are off; a control
    step overruns by overrun_s (its command arrives that much later)."""

    drop_rate: float = num(0.0, lo=0.0, hi=1.0)
    drop_at: tuple = rows([], width=2, lo=0.0)
    freeze_rate: float = num(0.0, lo=0.0, hi=1.0)
    freeze_at: tuple = rows([], width=2, lo=0.0)
    glare_rate: float = num(0.0, lo=0.0, hi=1.0)
    glare_at: tuple = rows([], width=2, lo=0.0)
    glare_radius_px: float = num(25.0, lo=1.0)
    noise_rate: float = num(0.0, lo=0.0, hi=1.0)
    noise_at: tuple = rows([], width=2, lo=0.0)
    noise_burst_std: float = num(40.0, lo=0.0)
    encoder_spike_rate: float = num(0.0, lo=0.0, hi=1.0)
    encoder_spike_at: tuple = rows([], width=2, lo=0.0)
    encoder_spike: float = num(0.05)
    stall_at: tuple = rows([], width=2, lo=0.0)
    stall_speed: float = num(0.0, lo=0.0, hi=1.0)
    lights_off_at: tuple = rows([], width=2, lo=0.0)
    overrun_rate: float = num(0.0, lo=0.0, hi=1.0)
    overrun_at: tuple = rows([], width=2, lo=0.0)
    overrun_s: float = num(0.05, lo=0.0)


#: What a run with a [faults] table reports of them: how many of each happened, and how many
#: control steps the loop held the plant still for want of a fresh measurement (runner.Loop).
FAULT_METRICS = ("dropped_frames", "frozen_frames", "glare_frames", "noise_frames", "encoder_spikes",
                 "stalled_s", "lights_off_frames", "overrun_steps", "blind_holds")


@dataclass(frozen=True)
class ColourVision:
    """Colour detection of marks (vision/colour.py): hue tolerance and the limits every mark shares."""

    hue_tol: int = integer(12, lo=1, hi=60)
    min_saturation: int = integer(120, lo=0, hi=255)
    min_value: int = integer(60, lo=0, hi=255)
    min_area_px: int = integer(6, lo=1)
    max_area_px: int = integer(3000, lo=1)
    max_elongation: float = num(2.5, lo=1.0)


@dataclass(frozen=True)
class TargetMark:
    """A painted mark on the organ, dropped onto it below world (x, y) (m): the target to keep
    centred; its paint colour (RGB, 0-1)."""

    position_m: tuple = vector([0.0, 0.0], n=2)
    radius_m: float = num(0.002, lo=0.0, lo_open=True)
    rgb: tuple = vector([0.1, 0.2, 0.9], n=3, lo=0.0, hi=1.0)


@dataclass(frozen=True)
class TargetVision(ColourVision):
    """The hue (OpenCV, 0-179) the detector looks for: the mark's, if the detector is right."""

    hue: int = integer(120, lo=0, hi=179)


@dataclass(frozen=True)
class Task:
    """A task as its module registers it (surgisim/tasks/, one module each): the tables a scenario
    of it reads, its metrics (the names [expect] may use, in print order), the cross-key checks run
    at load (each check(where, scenario) raises a ScenarioError), the simulation class built from a
    scenario, its Rerun recorder ("module:Class", imported only when a run records), and when its
    settled metrics start, if it has such a window (the CLI warns of a run that ends before)."""

    name: str
    sections: dict
    metrics: tuple
    simulation: type
    recorder: str
    checks: tuple = ()
    settle_s: object = None   # settle_s(scenario) -> s: when its settled metrics start (None: no such window)
    sequence: tuple = ()      # the feature names a [[sequence]] may use, the one the robot moves first (none: no sequence)
    sequence_inputs: int = 0  # how many inputs a sequence's moves drive
