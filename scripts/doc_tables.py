"""Generate the key tables of docs/tables.md and docs/tasks/TASK.md from surgisim/sections.py.

Keys, defaults and allowed values come from the dataclasses, units and meanings from MEANINGS
(a key without one is an error). Tables two tasks share go to docs/tables.md. The text between
`<!-- keys: NAME -->` and `<!-- /keys -->` is replaced; each page's hand-written table between
`<!-- metrics: TASK -->` and `<!-- /metrics -->` must name exactly the task's metrics.

  .venv/bin/python scripts/doc_tables.py [--check]   (--check: change nothing, exit 1 if stale)
"""
import argparse
import dataclasses
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from surgisim.fields import bounds  # noqa: E402
from surgisim.scenario import _with_part  # noqa: E402
from surgisim.tasks import TASKS  # noqa: E402

DOCS = ROOT / "docs"

#: Per dataclass, per key: (unit, meaning). A subclass inherits its bases' entries.
MEANINGS = {
    "Holder": {
        "urdf": ("", "the holder's URDF (read by Pinocchio and PyBullet)"),
        "trocar_xyz": ("m", "the trocar point in the world"),
        "trocar_rpy_deg": ("deg", "the trocar frame's roll, pitch, yaw in the world"),
        "q0": ("rad, rad, m, rad", "start joints: trocar_pitch, trocar_yaw, insertion, roll"),
        "time_constant_s": ("s", "the drives' first-order velocity lag (0: ideal); with drive = velocity_loop, 1 / the loop's gain"),
        "drive": ("", "the drives' model: a first-order lag, or each axis behind computed torque with a PI velocity loop, inertia error and friction (kinematics/axes.py)"),
        "integral_time_s": ("s", "velocity_loop: the PI's integral time (0: P alone)"),
        "inertia_ratio": ("", "velocity_loop: the true inertia over the computed torque's model"),
        "viscous_friction": ("1/s", "velocity_loop: viscous friction over the inertia"),
        "coulomb_friction": ("units/s²", "velocity_loop: Coulomb friction over the inertia (a joint at rest stays so under it)"),
        "accel_limit": ("rad/s², m/s²", "per joint ([]: unlimited)"),
        "velocity_limit": ("rad/s, m/s", "per joint ([]: the URDF's)"),
        "encoder_resolution": ("rad, m", "per joint: the encoders read the joints rounded to it (0: exact); a 19-bit encoder per rotation, 1 um on the insertion"),
        "encoder_noise_counts": ("counts", "the encoders' reading noise before the rounding, standard deviation: a still joint reads one count off 5% of the time mid-count"),
    },
    "Robot": {"camera_frame": ("", "the URDF link the camera rides on: `camera_0deg` or `camera_30deg`")},
    "Camera": {
        "fx": ("px", "focal length along u"),
        "fy": ("px", "focal length along v"),
        "cx": ("px", "principal point u (origin at the top-left pixel's centre)"),
        "cy": ("px", "principal point v"),
        "width": ("px", "image width"),
        "height": ("px", "image height"),
        "near_m": ("m", "near clipping plane"),
        "far_m": ("m", "far clipping plane"),
        "rate_hz": ("Hz", "frame rate"),
        "latency_s": ("s", "from exposure to delivery to vision"),
        "noise_std": ("grey levels", "Gaussian noise per pixel"),
        "exposure_s": ("s", "the sensor's integration time from each camera step (0: an instant); the blinking lights' on time per blink"),
        "blur_samples": ("", "renders averaged over the exposure, at the middles of its equal parts: motion blur (1: one render, none)"),
        "readout_s": ("s", "a rolling shutter: row r's exposure starts readout_s r / height after the top row's (0: a global shutter)"),
        "readout_bands": ("", "the rolling shutter's bands of rows, each rendered at its middle row's time (at most the image's height)"),
        "renderer": ("", "tiny: PyBullet's TinyRenderer; gl: OpenGL over EGL, the same image (docs/reference.md); "
                         "auto: gl where an EGL context can be made, else tiny (said on stderr; "
                         "$SURGISIM_RENDERER=tiny or gl forces it)"),
        "render_process": ("", "where gl draws: loop, the loop's process; own, a render process of its own beside "
                               "the loop, on another core (the same images; docs/reference.md); tiny draws in the loop's"),
    },
    "FixedCamera": {
        "eye_m": ("m", "the held laparoscope's centre, world"),
        "target_m": ("m", "the point it looks at, world"),
    },
    "BarePhantom": {
        "organ_mesh": ("", "organ mesh (OBJ)"),
        "organ_texture": ("", "its texture"),
        "cavity_mesh": ("", "cavity mesh (OBJ)"),
        "cavity_texture": ("", "its texture"),
        "position_m": ("m", "the phantom frame's origin, world"),
        "yaw_deg": ("deg", "the phantom's rotation about world z"),
    },
    "Phantom": {
        "highlights": ("m, m, deg", "specular streaks on the tissue below world [x, y], with a heading"),
        "highlight_size_m": ("m", "a streak's length and width"),
        "bright_patches": ("m", "static bright discs below world [x, y], with a radius"),
        "flashers": ("m, m, Hz", "lights blinking on their own below world [x, y], at a frequency"),
    },
    "OrganMotion": {
        "breathing_hz": ("Hz", "mean breathing rate (0: no breathing)"),
        "breathing_pp_m": ("m", "peak to peak along breathing_direction"),
        "breathing_n": ("", "exponent n of Lujan's curve"),
        "breathing_direction": ("", "inhale direction, phantom frame"),
        "breathing_rotation_deg": ("deg", "rotation about centre_m at peak inhale"),
        "breathing_depth_variability": ("", "relative SD of each breath's depth"),
        "breathing_period_variability": ("", "relative SD of each breath's period"),
        "heart_hz": ("Hz", "mean heart rate (0: no heartbeat)"),
        "heart_pp_m": ("m", "peak to peak per phantom axis x, y, z"),
        "heart_systole_s": ("s", "systole at RR = 1 s, scaling with sqrt(RR)"),
        "heart_rr_variability": ("", "relative SD of the RR interval, beat to beat"),
        "heart_rsa": ("", "respiratory sinus arrhythmia: RR shortened toward peak inhale"),
        "heart_amplitude_variability": ("", "relative SD of each beat's amplitude"),
        "rate_drift": ("", "bound of the slow relative drift of the mean rates"),
        "early_beat_probability": ("", "chance of a premature beat"),
        "rate_step": ("", "relative step of the heart rate (the breathing's if no heart)"),
        "rate_step_s": ("s", "when the step happens"),
        "profile": ("", "CSV trace t,x,y,z[,rx,ry,rz] replayed, looped, on top (\"\": none)"),
        "centre_m": ("m", "rotation centre, phantom frame"),
        "start_s": ("s", "the motion starts (the organ is still before)"),
        "ramp_s": ("s", "the motion fades in over this"),
    },
    "Laser": {
        "origin_m": ("m", "the laser, fixed in the world"),
        "aim_m": ("m", "the point it aims at, world"),
        "spot_radius_m": ("m", "the spot drawn on the tissue"),
    },
    "Vision": {
        "perception": ("", "the perception, \"package.module:Class\" (surgisim/parts.py); its own keys join this table"),
    },
    "SpotPerception.Params": {
        "threshold": ("grey level", "brightness a spot pixel exceeds"),
        "min_area_px": ("px", "smallest blob kept"),
        "max_area_px": ("px", "largest blob kept"),
        "max_elongation": ("", "longest over shortest axis of a blob kept"),
    },
    "Calibration": {
        "scale": ("", "multiplies every error below (0: the truth itself, an ideal calibration)"),
        "signs": ("", "the scalar errors' signs: drawn per seed, or plus (every belief over the truth) or minus"),
        "focal_error": ("", "relative error of the believed fx and fy (one factor, its sign drawn)"),
        "principal_point_error_px": ("px", "distance of the believed (cx, cy) from the true, its direction drawn"),
        "registration_error_m": ("m", "translation error of the camera's registration to the robot (hand-eye, "
                                      "or a fixed camera's pose), its direction drawn"),
        "registration_error_deg": ("deg", "rotation error of that registration, about an axis drawn"),
        "trocar_error_m": ("m", "translation error of the holder's base (the trocar frame), direction drawn"),
        "trocar_error_deg": ("deg", "rotation error of the trocar frame, about an axis drawn"),
        "delay_error_periods": ("control periods", "error of the believed compute delay, its sign drawn "
                                                   "(the belief at least 0)"),
        "lag_error": ("", "relative error of the believed drives' time constant, its sign drawn"),
        "led_error_m": ("m", "error of each LED's believed place along the shaft, each sign drawn"),
        "backlash_error": ("", "relative error of the believed backlash, its sign drawn"),
        "tool_length_error_m": ("m", "the instrument's tip along its shaft, as believed (the tasks with a fixed camera; a camera on the holder has it in its registration)"),
        "timestamp_jitter_s": ("s", "each frame's timestamp error (the controllers' time of the exposure), Gaussian, standard deviation; drawn per frame"),
    },
    "Gpc": {
        "horizon_s": ("s", "prediction horizon beyond the compute delay (0: twice the feedback's step-response time)"),
        "control_horizon": ("", "control horizon, periods (0, or more than the prediction horizon's: the prediction horizon's)"),
        "weight": ("s²", "weight on the commands' departure from the target's rate (0: matched to the gain's bandwidth)"),
    },
    "Timing": {
        "rate_hz": ("Hz", "control rate"),
        "compute_delay_s": ("s", "from a control step to its command acting"),
    },
    "Controller": {
        "law": ("", "the control law, \"package.module:Class\" (surgisim/parts.py); its own keys join this table"),
        "desired_px": ("px", "goal pixel ([]: the believed principal point cx, cy)"),
    },
    "PointIBVS.Params": {
        "dof": ("", "2: (w_x, w_y); 4: the whole feasible twist (w_x, w_y, w_z, v_z)"),
        "gain": ("1/s", "lambda"),
        "interaction": ("", "where L is evaluated: current, desired or mean feature"),
        "depth_m": ("m", "the depth estimate in L"),
    },
    "Run": {
        "duration_s": ("s", "simulated time"),
        "physics_dt_s": ("s", "physics step; rates and delays are whole numbers of it"),
        "seed": ("", "draws the image noise, the motion and its variability, the faults and the calibration errors' directions"),
        "record_image_hz": ("Hz", "rate of the images in a recording"),
        "observers": ("", "observers of the user's own, \"package.module:Class\" each (surgisim/parts.py); their METRICS join the task's"),
    },
    "Faults": {
        "drop_rate": ("per frame", "probability a frame is lost (never delivered)"),
        "drop_at": ("[s, s]", "intervals [start, duration] whose frames are lost"),
        "freeze_rate": ("per frame", "probability a frame is delivered with the previous frame's image"),
        "freeze_at": ("[s, s]", "intervals whose frames are frozen"),
        "glare_rate": ("per frame", "probability of a saturated disc on a frame"),
        "glare_at": ("[s, s]", "intervals whose frames have glare"),
        "glare_radius_px": ("px", "the glare disc's radius"),
        "noise_rate": ("per frame", "probability of a noise burst on a frame"),
        "noise_at": ("[s, s]", "intervals whose frames have a noise burst"),
        "noise_burst_std": ("grey levels", "the burst's Gaussian noise"),
        "encoder_spike_rate": ("per reading", "probability an encoder reading is off on one joint"),
        "encoder_spike_at": ("[s, s]", "intervals whose readings are off"),
        "encoder_spike": ("rad or m", "how far off"),
        "stall_at": ("[s, s]", "intervals the drives are stalled or slowed (not the endoscope's)"),
        "stall_speed": ("", "the drives' speed then, a fraction (0: stalled)"),
        "lights_off_at": ("[s, s]", "intervals the task's laser and LEDs are off"),
        "overrun_rate": ("per control step", "probability a control step overruns"),
        "overrun_at": ("[s, s]", "intervals whose control steps overrun"),
        "overrun_s": ("s", "how late an overrunning step's command arrives"),
    },
    "Lights": {
        "period_scale": ("camera periods", "length of a blink period (1: in step with the frames)"),
        "phase_s": ("s", "the schedule's offset from the first exposure"),
        "spot_radius_m": ("m", "laser spot radius"),
        "led_radius_m": ("m", "LED marker radius"),
    },
    "BlinkVision": {
        "diff_threshold": ("grey levels", "frame difference a feature pixel exceeds"),
        "min_area_px": ("px", "smallest blob kept"),
        "max_area_px": ("px", "largest blob kept"),
        "max_elongation": ("", "longest over shortest axis of a blob kept"),
        "max_motion_px": ("px", "how far a feature may move between frames k-2 and k"),
        "collinear_tol_px": ("px", "how far an LED may lie from the line of the three"),
        "carry_s": ("s", "how long a laser group with one spot hidden is completed from the last group (vision/blink.py; 0: never)"),
    },
    "KrupaStages": {
        "gain": ("1/s", "spot-centre servo gain k"),
        "depth_gain": ("1/s", "insertion servo gain k_d"),
        "desired_px": ("px", "spot-centre goal ([]: the camera's cx, cy)"),
        "depth_target_m": ("m", "tip-to-tissue distance D* to reach"),
        "identify_rate": ("rad/s", "rate of each open-loop identification move"),
        "identify_time_s": ("s", "duration dT of each move"),
        "identify_settle_s": ("s", "wait before reading the image after a move"),
        "retrieval_done_px": ("px", "retrieval ends within this of the goal ..."),
        "retrieval_done_hold_s": ("s", "... held this long"),
        "approach_mps": ("m/s", "blind insertion rate until the LEDs are seen"),
        "approach_max_m": ("m", "longest blind insertion"),
        "jw_px_per_rad": ("px/rad", "a given J_w [J11, J12, J21, J22] ([]: identify it)"),
    },
    "HeartController": {"mode": ("", "the tracking's law: predictive, feedback alone, or gpc ([gpc])")},
    "UncalibratedController": {
        "gain": ("1/s", "servo gain"),
        "probe_rad": ("rad", "first test move of each joint"),
        "max_rate": ("rad/s", "per-joint rate cap"),
        "approach_s": ("s", "time constant of the drive to a test position"),
        "arrive_tol": ("", "a test position is reached within this fraction of its move"),
        "broyden_alpha": ("", "Broyden step factor"),
        "min_step_rad": ("rad", "shortest move Broyden learns from"),
        "jacobian_px_per_rad": ("px/rad", "a starting Jacobian [J11, J12, J21, J22] ([]: test moves)"),
    },
    "ReachController": {
        "desired_px": ("px", "goal pixel ([]: the image centre ((width-1)/2, (height-1)/2))"),
        "done_px": ("px", "reached within this ..."),
        "hold": ("frames", "... for this many frames"),
    },
    "Marks": {
        "landmark_a_m": ("m", "world [x, y] above the organ where landmark_a is painted"),
        "landmark_b_m": ("m", "the same for landmark_b"),
        "landmark_radius_m": ("m", "the landmarks' radius"),
        "marker_radius_m": ("m", "the tip marker's radius"),
    },
    "ColourVision": {
        "hue_tol": ("hue", "hue tolerance (OpenCV hue, 0-179)"),
        "min_saturation": ("0-255", "saturation floor"),
        "min_value": ("0-255", "value floor"),
        "min_area_px": ("px", "smallest blob kept"),
        "max_area_px": ("px", "largest blob kept"),
        "max_elongation": ("", "longest over shortest axis of a blob kept"),
    },
    "MarkVision": {
        "marker_hue": ("hue", "the tip marker's hue (green)"),
        "landmark_a_hue": ("hue", "landmark_a's hue (blue)"),
        "landmark_b_hue": ("hue", "landmark_b's hue (cyan)"),
    },
    "TargetMark": {
        "position_m": ("m", "world [x, y] above the organ where the mark is painted"),
        "radius_m": ("m", "its radius"),
        "rgb": ("0-1", "its paint colour"),
    },
    "TargetVision": {"hue": ("hue", "the hue the detector looks for (the mark's, if right)")},
    "CompensationController": {
        "mode": ("", "feedback, predictive (feedback plus the predicted disturbance), or gpc ([gpc])"),
        "predictor": ("", "harmonic bank, repetitive (one period back) or last_sample (none)"),
        "gain": ("1/s", "feedback gain"),
        "breathing_hz": ("Hz", "nominal breathing rate the tracker starts from"),
        "heart_hz": ("Hz", "nominal heart rate (0: not modelled)"),
        "depth_m": ("m", "the depth estimate in the Jacobian"),
        "desired_px": ("px", "goal pixel ([]: the believed principal point cx, cy)"),
        "loop_model": ("", "the lead's compute delay and drives' lag: identified from the excitation, or the calibration's beliefs (no excitation)"),
        "excitation_s": ("s", "how long pitch and yaw follow the random binary excitation from the start, before the compensator"),
        "excitation_rate": ("rad/s", "the excitation's rate, its sign drawn each control period"),
        "jacobian": ("", "the image Jacobian: least squares over the excitation's frames (identification/jacobian.py; the model's where refused or without an excitation), or the believed model's"),
    },
    "Tracking": {
        "predictor": ("", "harmonic bank, repetitive (one period back) or last_sample (none)"),
        "gain": ("1/s", "the compensator's gain"),
        "breathing_hz": ("Hz", "nominal breathing rate the trackers start from"),
        "heart_hz": ("Hz", "nominal heart rate the trackers start from"),
        "start_s": ("s", "the compensator takes over (once Krupa's stages have positioned the tip)"),
        "harmonics": ("", "the bank's breathing and heart harmonics"),
        "process_std": ("m/√s", "random-walk densities of the breathing and heart components"),
        "bias_std": ("m/√s", "random-walk density of the bank's bias: the slow misfit it takes, which it predicts without a rate"),
        "loop_model": ("", "the lead's compute delay and drives' lag: identified from Krupa's stages, or the calibration's beliefs"),
    },
    "PointTarget": {"points_m": ("m", "the points, object frame")},
    "ObjectPose": {
        "xyz_m": ("m", "translation of cMo"),
        "thetau_deg": ("deg", "theta-u rotation of cMo"),
    },
    "GainSchedules": {
        "period_s": ("s", "sampling period"),
        "stop_sse": ("", "stop when the sum of squared errors (normalized) is below this"),
        "max_iterations": ("", "iteration cap"),
        "constant_gain": ("1/s", "the constant gain"),
        "adaptive_gain": ("1/s, 1/s, 1/s", "ViSP's adaptive gain: lambda(0), lambda(inf), slope at 0"),
        "best_gain_max": ("1/s", "candidate caps of the speed-capped gain"),
        "interaction": ("", "L at the current points, the desired ones or their mean (vpServo's CURRENT, DESIRED, MEAN)"),
        "pinv_rcond": ("", "pseudo-inverse cut-off: singular values below this times the largest are dropped (vpServo's 1e-6; 0: keep every nonzero one)"),
        "max_speed_mps": ("m/s", "twist saturation: the whole twist scaled down when a translation component exceeds this (vpSimulatorCamera: 1; 0: none)"),
        "max_rate_degps": ("deg/s", "the same for a rotation component (vpSimulatorCamera: 90; 0: none)"),
        "smooth_start_mu": ("1/s", "smooth start: the initial command faded out as exp(-mu t) (0: off)"),
        "smooth_start_form": ("", "initial: minus the initial command; visp: vpServo's formula, the initial term at the current gain"),
    },
    "DelayLoop": {
        "period_s": ("s", "sampling period"),
        "delay_frames": ("frames", "how late each command acts"),
        "gain": ("", "per-frame gain k = lambda period_s"),
        "frames": ("frames", "length of the response run"),
        "limit_frames": ("frames", "length of each stability trial"),
    },
    "UnknownObject": {
        "position_m": ("m", "world [x, y] the object rests below"),
        "semi_axes_m": ("m", "the ellipsoid's semi-axes along world x, y, z"),
        "rgb": ("0-1", "its colour"),
        "sink_m": ("m", "how far its lowest point sinks into the tissue"),
    },
    "CameraStart": {
        "eye_m": ("m", "the camera's start position, world"),
        "target_m": ("m", "the point it looks at, world"),
    },
    "Navigation": {
        "velocity_mps": ("m/s", "[Vx, Vy] along the camera's x and y axes"),
        "start_s": ("s", "travel starts (positioning before)"),
        "axis": ("", "the axis Delta: orthogonal to the motion in the image (Berry) or parallel"),
    },
    "BerryController": {
        "gain": ("1/s", "lambda"),
        "gamma": ("", "weight of the secondary task (2: travel at the navigation velocity)"),
        "z_estimate_m": ("m", "z* in the interaction matrix at equilibrium"),
        "desired_size_px": ("px", "L*, the object's desired length on Delta"),
    },
    "HsvRange": {
        "hsv_low": ("H, S, V", "lower corner (OpenCV: H 0-179, S and V 0-255)"),
        "hsv_high": ("H, S, V", "upper corner"),
        "min_area_px": ("px", "smallest region kept"),
    },
    "FrameRun": {
        "duration_s": ("s", "simulated time"),
        "seed": ("", "draws the image noise, the faults and the calibration errors' directions"),
        "record_image_hz": ("Hz", "rate of the images in a recording"),
        "observers": ("", "observers of the user's own, \"package.module:Class\" each (surgisim/parts.py); their METRICS join the task's"),
    },
    "FlexibleScope": {
        "urdf": ("", "the endoscope's URDF"),
        "base_xyz": ("m", "base position, world"),
        "base_rpy_deg": ("deg", "base orientation (base z: the insertion direction)"),
        "insertion_m": ("m", "insertion, held (within the URDF's joint limits: 0 .. 0.3 m for the bundled one)"),
        "roll_deg": ("deg", "roll, held (within the URDF's joint limits: -180 .. 180 for the bundled one)"),
        "motors0_rad": ("rad", "the two motors' start positions"),
    },
    "CableSection": {
        "cable_radius_m": ("m", "the cables' distance from the axis"),
        "pulley_radius_m": ("m/rad", "cable pulled per motor radian"),
        "backlash_rad": ("motor rad", "the true deadband width"),
        "dead_zone_rad": ("motor rad", "the true dead zone"),
        "compliance": ("", "cable compliance"),
        "initial_play": ("", "where each cable starts in its play: drawn uniformly per seed, or centred (the controller believes it centred)"),
    },
    "PatchVision": {
        "template_px": ("px", "the template's side"),
        "search_px": ("px", "search margin around the last position"),
        "min_score": ("", "correlation below which the patch is lost"),
        "patch_px": ("px", "the template's centre in the first frame ([]: the camera's cx, cy)"),
    },
    "EndoscopeController": {
        "mode": ("", "proportional, or repetitive (proportional plus repetitive control)"),
        "gain": ("1/s", "proportional gain"),
        "desired_px": ("px", "goal pixel ([]: the camera's cx, cy)"),
        "repetitive_gain": ("", "learning gain k_r"),
        "q_taps": ("", "taps of the Hann Q filter (odd)"),
        "lead_frames": ("control periods", "phase advance of the learning"),
        "breathing_hz": ("Hz", "nominal breathing rate the period estimate starts from"),
        "period_min_s": ("s", "shortest period the estimate may take"),
        "period_max_s": ("s", "longest period the estimate may take"),
        "backlash_compensation": ("", "inverse deadband on or off"),
        "identify_preload_rad": ("motor rad", "preload past the play before each step"),
        "identify_step_rad": ("motor rad", "identification step of each motor"),
        "identify_settle_s": ("s", "length of each identification stage"),
    },
}


def tables(task) -> dict:
    """A task's table classes; a table with a part (parts.py) with its default part's keys."""
    return {name: _with_part(cls, "", name, {}) for name, cls in task.sections.items()}


def meaning(cls, key: str) -> tuple[str, str]:
    for base in cls.__mro__:
        for name in (base.__qualname__, base.__name__):
            if key in MEANINGS.get(name, {}):
                return MEANINGS[name][key]
    raise SystemExit(f"doc_tables.py: no meaning for {cls.__name__}.{key}: add it to MEANINGS")


def check_meanings() -> None:
    """Every documented key exists in some table class."""
    classes = {c.__qualname__: c for task in TASKS.values() for cls in tables(task).values() for c in cls.__mro__}
    for name, keys in MEANINGS.items():
        fields = {f.name for f in dataclasses.fields(classes[name])} if name in classes else set()
        stale = [k for k in keys if k not in fields]
        if name not in classes or stale:
            raise SystemExit(f"doc_tables.py: MEANINGS has {name}.{', '.join(stale) or '*'}, not in sections.py")


def number(x) -> str:
    return f"{x:g}" if isinstance(x, (int, float)) and not isinstance(x, bool) else str(x)


def toml(value) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple):
        return "[" + ", ".join(toml(v) for v in value) + "]"
    return number(value)


def allowed(meta: dict, default_value) -> str:
    kind = meta["kind"]
    if kind in ("float", "int"):
        if meta.get("options"):
            return " or ".join(map(number, meta["options"]))
        return " ".join(filter(None, ("integer" if kind == "int" else "number", bounds(meta, ", "))))
    if kind == "choice":
        if meta["options"]:
            return ", ".join(f"`{o}`" for o in meta["options"])
        return '`"package.module:Class"`' if ":" in str(default_value) else "a link name"
    if kind == "vector":
        what = f"{meta['n']} numbers" if meta["n"] else "numbers"
        each = bounds(meta, ", ")
        return what + (f", each {each}" if each else "") + (", or []" if meta["allow_empty"] else "")
    if kind == "rows":
        return f"rows of {meta['width']} numbers" + (f", each {bounds(meta, ', ')}" if bounds(meta) else "")
    if kind == "names":
        return "a list of strings"
    return {"path": "a file" + (', or ""' if meta.get("allow_empty") else ""), "image": "an image file"}[kind]


def default(f: dataclasses.Field):
    return f.default_factory() if f.default is dataclasses.MISSING else f.default


def key_table(cls) -> list[str]:
    lines = ["| key | default | unit | allowed | meaning |", "|---|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        unit, text = meaning(cls, f.name)
        lines.append(f"| `{f.name}` | `{toml(default(f))}` | {unit} | {allowed(f.metadata, default(f))} | {text} |")
    return lines


def summary(cls) -> str:
    """The class docstring as one paragraph, or nothing."""
    doc = " ".join((cls.__doc__ or "").split())
    return "" if doc.startswith(cls.__name__ + "(") else doc   # dataclasses make one up


def users() -> dict:
    """class -> [(task, table name)] over every task."""
    out: dict = {}
    for task, spec in TASKS.items():
        for name, cls in tables(spec).items():
            out.setdefault(cls, []).append((task, name))
    return out


def shared(cls) -> bool:
    return len({task for task, _ in users()[cls]}) > 1


def anchor(cls) -> str:
    return cls.__name__.lower()


def task_keys(task: str) -> list[str]:
    spec = TASKS[task]
    lines = ["| table | kind | keys |", "|---|---|---|"]
    for name, cls in tables(spec).items():
        where = f"[{cls.__name__}](../tables.md#{anchor(cls)})" if shared(cls) else f"{cls.__name__} (below)"
        lines.append(f"| `[{name}]` | {where} | {', '.join(f.name for f in dataclasses.fields(cls))} |")
    for name, cls in tables(spec).items():
        if not shared(cls):
            lines += ["", f"### `[{name}]`: {cls.__name__}", ""]
            if summary(cls):
                lines += [summary(cls), ""]
            lines += key_table(cls)
    return lines


def shared_keys() -> list[str]:
    lines = []
    for cls, used in users().items():
        if not shared(cls):
            continue
        names = sorted({name for _, name in used})
        tasks = ", ".join(f"[{task}](tasks/{task}.md)" for task in dict.fromkeys(task for task, _ in used))
        lines += [f"### {cls.__name__}", "",
                  f"Read as {', '.join(f'`[{n}]`' for n in names)} by {tasks}." + (f" {summary(cls)}" if summary(cls) else ""),
                  ""] + key_table(cls) + [""]
    return lines[:-1]


def pages() -> dict:
    """{path: {marker name: generated lines}}."""
    out = {DOCS / "tables.md": {"shared": shared_keys()}}
    for task in TASKS:
        out[DOCS / "tasks" / f"{task}.md"] = {task: task_keys(task)}
    return out


def fill(text: str, name: str, lines: list[str], path: Path) -> str:
    pattern = re.compile(rf"(<!-- keys: {re.escape(name)} -->\n).*?(<!-- /keys -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"{path}: no <!-- keys: {name} --> ... <!-- /keys --> block")
    return pattern.sub(lambda m: m.group(1) + "\n".join(lines) + "\n" + m.group(2), text)


def metrics_errors(task: str, text: str, path: Path) -> list[str]:
    block = re.search(rf"<!-- metrics: {re.escape(task)} -->\n(.*?)<!-- /metrics -->", text, re.S)
    if block is None:
        return [f"{path}: no <!-- metrics: {task} --> ... <!-- /metrics --> block"]
    listed = re.findall(r"^\| `([a-z0-9_]+)`", block.group(1), re.M)
    expected = TASKS[task].metrics
    missing = [m for m in expected if m not in listed]
    extra = [m for m in listed if m not in expected]
    return [f"{path}: metrics table lacks {', '.join(missing)}"] * bool(missing) + \
           [f"{path}: metrics table names {', '.join(extra)}, not metrics of {task}"] * bool(extra)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if a page is stale")
    args = parser.parse_args()
    check_meanings()
    problems = []
    for path, blocks in pages().items():
        text = path.read_text()
        new = text
        for name, lines in blocks.items():
            new = fill(new, name, lines, path)
        if path.parent.name == "tasks":
            problems += metrics_errors(path.stem, new, path)
        if new != text:
            if args.check:
                problems.append(f"{path}: key tables stale (run scripts/doc_tables.py)")
            else:
                path.write_text(new)
                print(f"wrote {path.relative_to(ROOT)}")
    for p in problems:
        print(p, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
