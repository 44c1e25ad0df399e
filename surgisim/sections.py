"""Scenario sections: one frozen dataclass per TOML table, and which tables each task reads.

A scenario's top-level `task` picks the tables ("centering" by default): the laparoscope
centring a laser spot (eye-in-hand), Krupa's laser-pointing instrument (eye-to-hand), or a
free camera servoing on points in closed form (visp_four_points, discrete_delay).
Units are in the key names where they are not SI: *_deg degrees, *_px pixels, *_hz hertz.
"""
from dataclasses import dataclass

from surgisim import metrics
from surgisim.fields import choice, image, integer, num, path, rows, vector


@dataclass(frozen=True)
class Holder:
    """A fulcrum holder: its URDF, the trocar's pose in the world, the start joints."""

    urdf: str = path("robots/laparoscope_holder.urdf")
    trocar_xyz: tuple = vector([0.0, 0.0, 0.16], n=3)
    trocar_rpy_deg: tuple = vector([180.0, 0.0, 0.0], n=3)
    q0: tuple = vector([0.0, 0.0, 0.07, 0.0], n=4)  # trocar_pitch rad, trocar_yaw rad, insertion m, roll rad
    time_constant_s: float = num(0.0, lo=0.0)      # the drives' velocity response (0: ideal)
    accel_limit: tuple = vector([], n=4, lo=0.0)   # per joint, rad/s^2 or m/s^2; empty: unlimited
    velocity_limit: tuple = vector([], n=4, lo=1e-9)  # per joint, rad/s or m/s; empty: the URDF's


@dataclass(frozen=True)
class Robot(Holder):
    """The laparoscope holder; the camera rides on it (eye-in-hand)."""

    camera_frame: str = choice("camera_0deg")


@dataclass(frozen=True)
class Instrument(Holder):
    """The laser-pointing instrument on its holder; led_offsets_m is the calibration the depth
    estimator believes: each LED's distance behind the tip along the shaft (m), tip-most first."""

    urdf: str = path("robots/laser_instrument.urdf")
    led_offsets_m: tuple = vector([0.01, 0.03, 0.05], n=3, lo=0.0)


@dataclass(frozen=True)
class Camera:
    fx: float = num(280.0, lo=0.0, lo_open=True)
    fy: float = num(280.0, lo=0.0, lo_open=True)
    cx: float = num(159.5)
    cy: float = num(119.5)
    width: int = integer(320, lo=16, hi=4096)
    height: int = integer(240, lo=16, hi=4096)
    near_m: float = num(0.005, lo=0.0, lo_open=True)
    far_m: float = num(0.5, lo=0.0, lo_open=True)
    rate_hz: float = num(50.0, lo=0.0, lo_open=True)
    latency_s: float = num(0.02, lo=0.0)
    noise_std: float = num(2.0, lo=0.0)  # grey levels, Gaussian, per pixel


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
class Laser:
    origin_m: tuple = vector([0.06, 0.04, 0.16], n=3)
    aim_m: tuple = vector([0.0, 0.0, 0.03], n=3)
    spot_radius_m: float = num(0.0012, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class Vision:
    threshold: int = integer(200, lo=1, hi=254)
    min_area_px: int = integer(6, lo=1)
    max_area_px: int = integer(2000, lo=1)
    max_elongation: float = num(2.0, lo=1.0)


@dataclass(frozen=True)
class Timing:
    rate_hz: float = num(50.0, lo=0.0, lo_open=True)
    compute_delay_s: float = num(0.0, lo=0.0)


@dataclass(frozen=True)
class Controller(Timing):
    """The law (parts.py: "package.module:Class", the bundled point IBVS by default; its own keys
    join this table), the spot's goal and the calibration the law is given."""

    law: str = choice("surgisim.control.ibvs:PointIBVS")
    desired_px: tuple = vector([], n=2)  # empty: the image centre (cx, cy) of the calibration
    intrinsics: tuple = vector([], n=4)  # calibration [fx, fy, cx, cy]; empty: the true camera's


@dataclass(frozen=True)
class Run:
    duration_s: float = num(5.0, lo=0.0, lo_open=True)
    physics_dt_s: float = num(0.002, lo=1e-5, hi=0.1)
    seed: int = integer(0, lo=0)
    record_image_hz: float = num(25.0, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class Lights:
    """Blink schedule of the instrument's lasers and LEDs against the camera's frames.

    Lasers fire during even blink periods, LEDs during odd ones, each for exposure_s at the start
    of its period; a blink period lasts period_scale camera periods and starts phase_s after the
    first exposure (1, 0: in step with the frames, lasers lighting exactly the even exposures and
    LEDs the odd ones). Each exposure lasts exposure_s; a light on for part of it shows at that
    fraction of its brightness.
    """

    period_scale: float = num(1.0, lo=0.0, lo_open=True)
    phase_s: float = num(0.0)
    exposure_s: float = num(0.004, lo=0.0, lo_open=True)
    spot_radius_m: float = num(0.001, lo=0.0, lo_open=True)
    led_radius_m: float = num(0.0013, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class BlinkVision:
    """Temporal high-pass detection (vision/blink.py)."""

    diff_threshold: int = integer(50, lo=1, hi=254)
    min_area_px: int = integer(4, lo=1)
    max_area_px: int = integer(400, lo=1)
    max_elongation: float = num(2.0, lo=1.0)
    max_motion_px: int = integer(6, lo=0)
    collinear_tol_px: float = num(1.0, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class KrupaController(Timing):
    """Identification, retrieval and positioning (seed 003, "Control of the position of the spot")."""

    gain: float = num(2.0, lo=0.0)                 # spot-centre servo, 1/s
    depth_gain: float = num(2.0, lo=0.0)           # insertion servo, 1/s
    desired_px: tuple = vector([], n=2)            # empty: the image centre
    depth_target_m: float = num(0.01, lo=0.0, lo_open=True)
    identify_rate: float = num(0.1, lo=0.0, lo_open=True)    # rad/s of each open-loop move
    identify_time_s: float = num(0.4, lo=0.0, lo_open=True)  # dT of each move
    identify_settle_s: float = num(0.1, lo=0.0)             # wait before reading the image
    retrieval_done_px: float = num(2.0, lo=0.0, lo_open=True)
    retrieval_done_hold_s: float = num(0.3, lo=0.0)
    approach_mps: float = num(0.02, lo=0.0)                  # blind insertion until the markers show
    approach_max_m: float = num(0.08, lo=0.0)
    jw_px_per_rad: tuple = vector([], n=4)                   # [J11, J12, J21, J22]; empty: identify


@dataclass(frozen=True)
class HeartController(KrupaController):
    """Krupa's stages, then the tracking's law (control/compensation.py): "predictive" or "feedback"."""

    mode: str = choice("predictive", "feedback", "predictive")


@dataclass(frozen=True)
class UncalibratedController(Timing):
    """Uncalibrated servoing (control/uncalibrated_servo.py): test moves, then Broyden updates."""

    gain: float = num(2.0, lo=0.0, lo_open=True)               # 1/s
    probe_rad: float = num(0.01, lo=0.0, lo_open=True)         # first test move of each joint
    max_rate: float = num(0.3, lo=0.0, lo_open=True)           # rad/s
    approach_s: float = num(0.06, lo=0.0, lo_open=True)        # drive to a test position
    arrive_tol: float = num(0.01, lo=0.0, lo_open=True)        # fraction of the test move
    broyden_alpha: float = num(0.5, lo=0.0, lo_open=True, hi=1.0)
    min_step_rad: float = num(0.002, lo=0.0)                   # shortest move Broyden learns from
    jacobian_px_per_rad: tuple = vector([], n=4)               # [J11, J12, J21, J22] to start from; empty: test moves


@dataclass(frozen=True)
class ReachController(UncalibratedController):
    """The uncalibrated reach: the spot to desired_px, done within done_px for hold frames."""

    desired_px: tuple = vector([], n=2)                        # empty: the image centre
    done_px: float = num(0.3, lo=0.0, lo_open=True)
    hold: int = integer(5, lo=1)


@dataclass(frozen=True)
class Marks:
    """The alignment task's features: two painted landmarks dropped onto the organ below world
    (x, y) (m), and the coloured marker at the instrument's tip."""

    landmark_a_m: tuple = vector([0.0, 0.01], n=2)
    landmark_b_m: tuple = vector([0.02, -0.01], n=2)
    landmark_radius_m: float = num(0.0015, lo=0.0, lo_open=True)
    marker_radius_m: float = num(0.0015, lo=0.0, lo_open=True)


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
class MarkVision(ColourVision):
    """The alignment task's marks, each by its OpenCV hue (0-179)."""

    marker_hue: int = integer(60, lo=0, hi=179)          # green
    landmark_a_hue: int = integer(120, lo=0, hi=179)     # blue
    landmark_b_hue: int = integer(90, lo=0, hi=179)      # cyan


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
class CompensationController(Timing):
    """Disturbance rejection (control/compensation.py): "feedback" or "predictive" (feedback plus
    the predicted disturbance), with the predictor "harmonic" (prediction/harmonic.py),
    "repetitive" (one period back) or "last_sample" (none). breathing_hz and heart_hz are the
    nominal rates the trackers start from and the repetitive predictor's period uses (0: that
    component is not modelled). The Jacobian is the calibrated model's at the start (the
    intrinsics and the depth estimate depth_m, both possibly wrong), towards desired_px; its lead
    is compute_delay_s plus the drives' lag it believes (time_constant_s, which also smooths the
    fed-forward rate)."""

    mode: str = choice("predictive", "feedback", "predictive")
    predictor: str = choice("harmonic", "harmonic", "repetitive", "last_sample")
    gain: float = num(3.0, lo=0.0, lo_open=True)
    breathing_hz: float = num(0.25, lo=0.0)
    heart_hz: float = num(0.0, lo=0.0)
    depth_m: float = num(0.07, lo=0.0, lo_open=True)
    desired_px: tuple = vector([], n=2)                  # empty: the image centre
    intrinsics: tuple = vector([], n=4)                  # calibration [fx, fy, cx, cy]; empty: the true camera's
    time_constant_s: float = num(0.0, lo=0.0)            # the drives' lag the controller believes, s


@dataclass(frozen=True)
class Tracking:
    """The heart task: from start_s on (once Krupa's stages have positioned the instrument) the
    compensator (control/compensation.py) keeps the tip where it is then relative to the target
    mark, by controller.mode's law; predictor, gain (1/s) and the nominal rates (Hz) as the
    breathing task's [controller]; the harmonic bank's harmonics and process noise; the lead of
    the prediction is controller.compute_delay_s + time_constant_s (which also smooths the
    fed-forward rate)."""

    predictor: str = choice("harmonic", "harmonic", "repetitive", "last_sample")
    gain: float = num(30.0, lo=0.0, lo_open=True)
    breathing_hz: float = num(0.25, lo=0.0)
    heart_hz: float = num(1.2, lo=0.0)
    start_s: float = num(1.5, lo=0.0)
    harmonics: tuple = vector([3, 6], n=2, lo=1)              # the bank's breathing and heart harmonics
    process_std: tuple = vector([5e-5, 4.5e-4], n=2, lo=0.0)  # their random walks, m/sqrt(s)
    time_constant_s: float = num(0.0, lo=0.0)                # the drives' lag the controller believes, s


SQUARE_M = [[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]]


@dataclass(frozen=True)
class PointTarget:
    """The points a free camera servoes on, in the object frame (m); ViSP's tutorial square."""

    points_m: tuple = rows(SQUARE_M, width=3)


@dataclass(frozen=True)
class ObjectPose:
    """The object's pose in the camera frame, cMo: translation (m) and theta-u rotation vector
    (degrees), as ViSP's vpHomogeneousMatrix(tx, ty, tz, tux, tuy, tuz)."""

    xyz_m: tuple = vector([0.0, 0.0, 0.75], n=3)
    thetau_deg: tuple = vector([0.0, 0.0, 0.0], n=3)


@dataclass(frozen=True)
class GainSchedules:
    """Closed-form point IBVS of a free camera (control/free_camera.py) under three gains: constant,
    ViSP's adaptive [lambda(0), lambda(inf), slope at 0], and the best of the speed-capped gains
    (control/gains.py SpeedCappedGain) with the caps the adaptive run reaches, over the candidate
    best_gain_max values (1/s; each at most 1 / period_s, past which the discrete error would
    change sign every step)."""

    period_s: float = num(0.04, lo=0.0, lo_open=True)
    stop_sse: float = num(1e-4, lo=0.0, lo_open=True)
    max_iterations: int = integer(2000, lo=1)
    constant_gain: float = num(0.5, lo=0.0, lo_open=True)
    adaptive_gain: tuple = vector([4.0, 0.4, 30.0], n=3, lo=0.0)
    best_gain_max: tuple = vector([1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 20.0, 25.0], lo=0.0)


@dataclass(frozen=True)
class DelayLoop:
    """Seed 004's discrete-time 2D loop (section 3.1.3): points IBVS with L computed beforehand at
    the goal, commands acting delay_frames sampling periods late; gain is the per-frame gain
    k = lambda period_s (dimensionless). The stability search runs limit_frames frames per trial
    from a start 1000 times closer to the goal (the linear regime)."""

    period_s: float = num(0.04, lo=0.0, lo_open=True)
    delay_frames: int = integer(1, lo=0, hi=20)
    gain: float = num(0.34, lo=0.0, lo_open=True)
    frames: int = integer(60, lo=2)
    limit_frames: int = integer(300, lo=20)


@dataclass(frozen=True)
class UnknownObject:
    """Berry's unknown object (tasks/berry.py): an ellipsoid, axes along the world's, resting on
    the organ below position_m = [x, y] (world, m) with its lowest point sink_m into the tissue;
    rgb its colour (0-1 each)."""

    position_m: tuple = vector([0.0, 0.0], n=2)
    semi_axes_m: tuple = vector([0.012, 0.009, 0.007], n=3, lo=1e-4)
    rgb: tuple = vector([0.15, 0.3, 0.85], n=3, lo=0.0, hi=1.0)
    sink_m: float = num(0.001, lo=0.0)


@dataclass(frozen=True)
class CameraStart:
    """A free camera's start pose: at eye_m looking at target_m (world, m; world -y at the image
    bottom)."""

    eye_m: tuple = vector([0.004, -0.01, 0.125], n=3)
    target_m: tuple = vector([0.0, 0.004, 0.04], n=3)


@dataclass(frozen=True)
class Navigation:
    """Berry's secondary task: travel at velocity_mps = [Vx, Vy] along the camera's x and y axes
    from start_s on; the projection axis Delta "orthogonal" to that direction in the image (Berry)
    or "parallel" to it."""

    velocity_mps: tuple = vector([-0.007, 0.0], n=2)
    start_s: float = num(3.0, lo=0.0)
    axis: str = choice("orthogonal", "orthogonal", "parallel")


@dataclass(frozen=True)
class BerryController:
    """Berry's hybrid law (eq. 14): gain lambda (1/s), gamma (weight of the secondary task; 2 moves
    the camera at the navigation velocity), the depth estimate z* (m) of the interaction matrix at
    equilibrium, and L* as the object's desired length on Delta (px)."""

    gain: float = num(3.0, lo=0.0, lo_open=True)
    gamma: float = num(2.0, lo=0.0)
    z_estimate_m: float = num(0.065, lo=0.0, lo_open=True)
    desired_size_px: float = num(72.0, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class HsvRange:
    """Colour segmentation: pixels within [hsv_low, hsv_high] (OpenCV's H 0-179, S and V 0-255),
    the largest 8-connected region, at least min_area_px."""

    hsv_low: tuple = vector([100.0, 100.0, 40.0], n=3, lo=0.0, hi=255.0)
    hsv_high: tuple = vector([130.0, 255.0, 255.0], n=3, lo=0.0, hi=255.0)
    min_area_px: int = integer(30, lo=1)


@dataclass(frozen=True)
class FrameRun:
    """A run stepped once per camera frame (no separate physics step)."""

    duration_s: float = num(10.0, lo=0.0, lo_open=True)
    seed: int = integer(0, lo=0)
    record_image_hz: float = num(25.0, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class FlexibleScope:
    """The flexible endoscope (robots/flexible_endoscope.urdf): its base pose in the world (base z
    the insertion direction), the insertion (m) and roll held, the motors' start positions (rad)."""

    urdf: str = path("robots/flexible_endoscope.urdf")
    base_xyz: tuple = vector([0.0, 0.0, 0.17], n=3)
    base_rpy_deg: tuple = vector([180.0, 0.0, 0.0], n=3)
    insertion_m: float = num(0.03, lo=0.0)
    roll_deg: float = num(0.0)
    motors0_rad: tuple = vector([0.0, 0.0], n=2)


@dataclass(frozen=True)
class CableSection:
    """The cable transmission's truth (kinematics/transmission.py CableTransmission): cable and
    pulley radii (m, m/rad), backlash and dead zone (motor rad), compliance (dimensionless)."""

    cable_radius_m: float = num(0.0035, lo=0.0, lo_open=True)
    pulley_radius_m: float = num(0.006, lo=0.0, lo_open=True)
    backlash_rad: float = num(0.05, lo=0.0)
    dead_zone_rad: float = num(0.0, lo=0.0)
    compliance: float = num(0.0, lo=0.0)


@dataclass(frozen=True)
class PatchVision:
    """Area-of-interest tracking (vision/tracking.py): template side and search margin (px), the
    score below which the patch is lost, the template's centre (empty: the image centre)."""

    template_px: int = integer(24, lo=4)
    search_px: int = integer(12, lo=1)
    min_score: float = num(0.6, lo=-1.0, hi=1.0)
    patch_px: tuple = vector([], n=2)


@dataclass(frozen=True)
class EndoscopeController(Timing):
    """control/endoscope_servo.py: the law (gain 1/s), the repetitive controller (gain k_r, odd Q
    taps, lead, the nominal breathing rate it starts from, the periods it may estimate, s), the backlash
    compensation and the backlash b it believes (motor rad), the identification moves (motor rad,
    each stage settle_s)."""

    mode: str = choice("repetitive", "repetitive", "proportional")
    gain: float = num(4.0, lo=0.0, lo_open=True)
    desired_px: tuple = vector([], n=2)
    repetitive_gain: float = num(0.9, lo=0.0, hi=2.0)
    q_taps: int = integer(7, lo=1)
    lead_frames: int = integer(7, lo=0)            # the repetitive learning's phase advance, control periods
    breathing_hz: float = num(0.3, lo=0.0, lo_open=True)
    period_min_s: float = num(2.0, lo=0.0, lo_open=True)
    period_max_s: float = num(6.0, lo=0.0, lo_open=True)
    backlash_compensation: str = choice("on", "on", "off")
    backlash_rad: float = num(0.05, lo=0.0)
    identify_preload_rad: float = num(0.04, lo=0.0)
    identify_step_rad: float = num(0.02, lo=0.0, lo_open=True)
    identify_settle_s: float = num(0.32, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class Task:
    """The tables a task reads, its metrics (the names [expect] may use)."""

    sections: dict
    metrics: tuple
    sequence: tuple = ()      # the feature names a [[sequence]] may use, the one the robot moves first (none: no sequence)
    sequence_inputs: int = 0  # how many inputs a sequence's moves drive


ALIGNMENT_FEATURES = ("marker", "landmark_a", "landmark_b")


TASKS = {
    "centering": Task({"robot": Robot, "camera": Camera, "phantom": Phantom, "laser": Laser, "vision": Vision,
                       "controller": Controller, "run": Run}, metrics.CENTERING),
    "krupa": Task({"instrument": Instrument, "camera": FixedCamera, "phantom": Phantom, "lights": Lights,
                   "vision": BlinkVision, "controller": KrupaController, "run": Run}, metrics.KRUPA),
    "heart": Task({"instrument": Instrument, "camera": FixedCamera, "phantom": Phantom, "motion": OrganMotion,
                   "lights": Lights, "vision": BlinkVision, "target": TargetMark, "target_vision": TargetVision,
                   "controller": HeartController, "tracking": Tracking, "run": Run}, metrics.HEART),
    "uncalibrated": Task({"robot": Robot, "camera": Camera, "phantom": Phantom, "laser": Laser, "vision": Vision,
                          "controller": ReachController, "run": Run}, metrics.UNCALIBRATED),
    "alignment": Task({"instrument": Instrument, "camera": FixedCamera, "phantom": Phantom, "marks": Marks,
                       "vision": MarkVision, "controller": UncalibratedController, "run": Run}, metrics.ALIGNMENT,
                      sequence=ALIGNMENT_FEATURES, sequence_inputs=2),
    "visp_four_points": Task({"target": PointTarget, "start": ObjectPose, "goal": ObjectPose,
                              "servo": GainSchedules}, metrics.VISP_FOUR_POINTS),
    "discrete_delay": Task({"target": PointTarget, "start": ObjectPose, "goal": ObjectPose, "loop": DelayLoop},
                           metrics.DISCRETE_DELAY),
    "breathing": Task({"robot": Robot, "camera": Camera, "phantom": Phantom, "motion": OrganMotion,
                       "target": TargetMark, "vision": TargetVision, "controller": CompensationController, "run": Run},
                      metrics.BREATHING),
    "berry": Task({"phantom": BarePhantom, "object": UnknownObject, "camera": Camera, "start": CameraStart,
                   "navigation": Navigation, "controller": BerryController, "vision": HsvRange, "run": FrameRun},
                  metrics.BERRY),
    "endoscope": Task({"endoscope": FlexibleScope, "transmission": CableSection, "camera": Camera,
                       "phantom": BarePhantom, "motion": OrganMotion, "vision": PatchVision,
                       "controller": EndoscopeController, "run": Run}, metrics.ENDOSCOPE),
}
