"""The cable transmission: cable geometry round trips, the backlash deadband and its hysteresis
loop, the dead zone, and the backlash in degrees of bending."""
import numpy as np
import pytest

from surgisim.kinematics.transmission import (Backlash, CableDrive, CableTransmission, backlash_deg,
                                              bending_from_cables, bending_per_motor, cable_displacements,
                                              cables_from_motors, dead_zone, motors_from_cables)

D, R = 0.0035, 0.006  # cable radius, pulley radius (m)


def triangle(amplitude: float, cycles: int, samples_per_cycle: int = 4000) -> np.ndarray:
    """0 -> +A -> -A -> ... -> 0, piecewise linear, starting upwards."""
    t = np.arange(cycles * samples_per_cycle + 1) / samples_per_cycle
    return amplitude * (2.0 / np.pi) * np.arcsin(np.sin(2 * np.pi * t))


def test_cable_displacements_follow_the_four_cable_formula():
    """dl_i = -d theta cos(phi - sigma_i), sigma_i = 0, 90, 180, 270 degrees."""
    theta, phi = np.radians(70.0), np.radians(-35.0)
    dl = cable_displacements([theta * np.cos(phi), theta * np.sin(phi)], D)
    sigma = np.radians([0.0, 90.0, 180.0, 270.0])
    assert np.abs(dl - (-D * theta * np.cos(phi - sigma))).max() < 1e-17
    assert dl[0] < 0 < dl[2]  # bending towards +x (phi = -35 deg) shortens the +x cable


def test_round_trips_through_the_cables():
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(200):
        bend = rng.uniform(-np.pi, np.pi, 2)
        dl = cable_displacements(bend, D)
        worst = max(worst, np.abs(cable_displacements(bending_from_cables(dl, D), D) - dl).max())  # m
        worst = max(worst, np.abs(bending_from_cables(dl, D) - bend).max())  # rad
        motors = rng.uniform(-3.0, 3.0, 2)
        cables = cables_from_motors(motors, R)
        worst = max(worst, np.abs(motors_from_cables(cables, R) - motors).max())
        # motor -> cable -> bending -> cable -> motor
        worst = max(worst, np.abs(motors_from_cables(cable_displacements(bending_from_cables(cables, D), D), R)
                                  - motors).max())
    assert worst < 1e-12, worst


def test_ideal_motors_bend_by_r_over_d_and_common_mode_is_ignored():
    bend = bending_from_cables(cables_from_motors([0.2, -0.1], R), D)
    assert np.abs(bend - np.array([0.2, -0.1]) * R / D).max() < 1e-15
    # motor 1 pulls cable 0 (+x) and releases cable 2; motor 2 leaves them
    assert np.array_equal(np.sign(cables_from_motors([1.0, 0.0], R)), [-1, 0, 1, 0])
    assert np.abs(bending_from_cables(np.full(4, 1e-3), D)).max() < 1e-18


def test_backlash_holds_inside_the_band_and_follows_outside():
    b = 0.1
    play = Backlash(b, 0.0)
    for x in (0.03, -0.05, 0.05, -0.02):  # within b/2 of the held output: no motion at all
        assert play(x) == 0.0
    assert play(0.3) == 0.3 - b / 2  # pushed: b/2 behind the input, exactly
    assert play(0.26) == 0.3 - b / 2  # reversed by less than b: holds
    assert play(0.1) == 0.1 + b / 2  # reversed by more than b: follows b/2 ahead
    # per motor, with its own width and state
    two = Backlash([0.1, 0.4], [0.0, 0.0])
    assert np.array_equal(two([0.1, 0.1]), [0.05, 0.0])


def test_triangle_input_traces_a_hysteresis_loop_of_width_b():
    b, A = 0.1, 0.3
    play = Backlash(b, 0.0)
    x = triangle(A, cycles=3)
    y = np.array([play(xi) for xi in x])
    last = slice(len(x) - 4001, len(x))  # the last cycle, on the closed loop
    xs, ys = x[last], y[last]
    rising = np.diff(ys, prepend=ys[0]) > 0
    falling = np.diff(ys, prepend=ys[0]) < 0
    width = np.mean(xs[rising] - ys[rising]) - np.mean(xs[falling] - ys[falling])  # input gap at equal output
    area = 0.5 * abs(np.dot(xs[:-1], ys[1:]) - np.dot(xs[1:], ys[:-1]))  # shoelace
    assert abs(width - b) < 1e-12, width
    assert abs(area / (b * (2 * A - b)) - 1) < 1e-3, area
    assert abs(ys.max() - (A - b / 2)) < 1e-12 and abs(ys.min() + (A - b / 2)) < 1e-12


def test_dead_zone():
    x = np.linspace(-0.2, 0.2, 401)
    y = dead_zone(x, 0.05)
    inside = np.abs(x) <= 0.05
    assert np.all(y[inside] == 0.0)
    assert np.abs(y[~inside] - (x[~inside] - 0.05 * np.sign(x[~inside]))).max() < 1e-16
    assert np.array_equal(dead_zone(x, 0.0), x)


def test_backlash_deg_is_the_bending_lag_on_reversal():
    """Defaults: b = 0.05 rad of motor, r/d = 1.71: 4.91 degrees of bending, measured on the loop."""
    params = CableTransmission()
    assert abs(backlash_deg(params) - np.degrees(0.05 * R / D)) < 1e-12 and backlash_deg(params) >= 4.0
    drive = CableDrive(params)
    motor = triangle(0.5, cycles=2)
    bend_x = np.array([drive([m, 0.0])[0] for m in motor])
    # at the same motor position, going up and coming down: the bending differs by b r/d
    up, down = bend_x[4500], bend_x[5500]  # motor at +0.25 rising, then falling (second cycle)
    assert abs(motor[4500] - motor[5500]) < 1e-12
    assert abs(np.degrees(down - up) - backlash_deg(params)) < 1e-9, np.degrees(down - up)


def test_dead_zone_and_backlash_delay_the_first_motion_and_compliance_scales_the_slope():
    params = CableTransmission(backlash=0.04, dead_zone=0.03, compliance=0.25)
    drive = CableDrive(params)
    motor = np.linspace(0.0, 0.2, 2001)  # 1e-4 rad steps
    bend = np.array([drive([0.0, m])[1] for m in motor])
    first = motor[np.argmax(bend > 0)]
    assert abs(first - (0.02 + 0.03)) < 1.5e-4, first  # b/2 + dead zone of lost motion
    slope = (bend[-1] - bend[-501]) / (motor[-1] - motor[-501])
    assert abs(slope / (R / D) - 0.8) < 1e-9 and abs(slope - bending_per_motor(params)) < 1e-9
    assert np.all(bend[motor < 0.05 - 1e-9] == 0.0)


def test_parameters_are_validated():
    with pytest.raises(ValueError):
        CableTransmission(cable_radius=0.0)
    with pytest.raises(ValueError):
        CableTransmission(backlash=-0.01)


@pytest.mark.parametrize("play, moves", [(0.25, False), (-0.25, True)])
def test_where_the_play_starts_sets_how_far_the_first_move_is_swallowed(play, moves):
    """The cable resting a quarter of the play ahead of the motor: a first move of 0.7 b is all
    taken up (the output waits until the motor is b / 2 past it, 0.75 b); a quarter behind, the
    cable is caught after 0.25 b and the section bends."""
    params = CableTransmission(backlash=0.04)
    drive = CableDrive(params, motors=(0.0, 0.0), play=(play * 0.04, 0.0))
    rest = drive((0.0, 0.0))
    bent = drive((0.7 * 0.04, 0.0))
    assert (abs(bent[0] - rest[0]) > 1e-4) == moves and bent[1] == pytest.approx(rest[1])
