"""The loop's history rows (runner.Rows): what a list of arrays gave, in one growing array."""
import numpy as np

from surgisim.runner import Rows


def test_rows_read_as_the_list_of_rows_they_replace():
    rng = np.random.default_rng(0)
    poses = [rng.normal(size=(4, 4)) for _ in range(100)]     # past the first capacity (16) twice over
    rows = Rows()
    assert len(rows) == 0 and np.array(rows).shape == (0,) and not rows
    for pose in poses:
        rows.append(pose)
    np.testing.assert_array_equal(np.array(rows), np.array(poses))
    assert len(rows) == 100 and np.array(rows).dtype == np.float64
    np.testing.assert_array_equal(rows[-1], poses[-1])
    np.testing.assert_array_equal(np.array([r for r in rows]), np.array(poses))
    copied = np.array(rows)
    copied[0] = 0.0                                           # np.array copies: the rows keep their values
    np.testing.assert_array_equal(rows[0], poses[0])
    times = Rows()
    for t in (0.0, 0.02, 0.04):
        times.append(t)
    np.testing.assert_array_equal(np.array(times), [0.0, 0.02, 0.04])
