"""The spot detector: sub-pixel centroid, and rejection of bright things that are not the spot;
its ring median is numpy's to the bit; OpenCV runs in one thread wherever surgisim is imported."""
import subprocess
import sys

import cv2
import numpy as np

from surgisim.vision.components import regions
from surgisim.vision.spots import SpotDetectorParams, _median, bright_blobs, detect_spot

PARAMS = SpotDetectorParams(threshold=180, min_area_px=6, max_area_px=2000, max_elongation=2.0)


def tissue(rng):
    img = np.full((240, 320, 3), (150, 55, 45), np.uint8)
    return np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)


def draw_disc(img, u, v, r, colour=(220, 250, 220), scale=16):
    """Anti-aliased disc at a sub-pixel centre (drawn at 1/16 px resolution)."""
    cv2.circle(img, (int(round(u * scale)), int(round(v * scale))), int(r * scale), colour, -1, cv2.LINE_AA, shift=4)


def test_subpixel_centroid_of_a_disc():
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(20):
        u, v = rng.uniform(30, 290), rng.uniform(30, 210)
        img = tissue(rng)
        draw_disc(img, u, v, 5.0)
        det = detect_spot(img, PARAMS)
        assert det.status == "found"
        worst = max(worst, np.hypot(det.spot.u - u, det.spot.v - v))
    assert worst < 0.1, worst


def test_streak_and_glare_are_rejected_spot_kept():
    rng = np.random.default_rng(1)
    img = tissue(rng)
    draw_disc(img, 200.3, 80.7, 5.0)
    cv2.line(img, (40, 40), (80, 55), (255, 255, 255), 3)          # specular streak: long and thin
    cv2.circle(img, (100, 180), 40, (255, 255, 255), -1)            # large glare: too big
    det = detect_spot(img, PARAMS)
    assert det.status == "found"
    assert np.hypot(det.spot.u - 200.3, det.spot.v - 80.7) < 0.1
    assert len(det.rejected) == 2


def test_two_spot_like_blobs_are_ambiguous_not_guessed():
    rng = np.random.default_rng(2)
    img = tissue(rng)
    draw_disc(img, 100, 100, 5.0)
    draw_disc(img, 220, 150, 5.0)
    det = detect_spot(img, PARAMS)
    assert det.spot is None and det.status == "ambiguous"


def test_nothing_bright_means_not_found():
    det = detect_spot(tissue(np.random.default_rng(3)), PARAMS)
    assert det.spot is None and det.status == "not found"


def test_a_region_darker_than_its_ring_has_its_own_centroid():
    """A pixel just over the threshold ringed by a brighter region 2-3 px away: nothing in it stands
    above the ring's median, so no weight to centre by (was a NaN centroid, and then a ValueError
    in vision/blink.py: a heart_tracking run with camera.noise_std = 60)."""
    grey = np.zeros((21, 21), np.uint8)
    grey[7:14, 7:14] = 200
    grey[8:13, 8:13] = 0
    grey[10, 10] = 60
    blob = next(b for b in bright_blobs(grey, 50) if b.area == 1)
    assert (blob.u, blob.v) == (10.0, 10.0)


def test_the_ring_median_is_numpys_to_the_bit():
    """Odd and even counts, integer grey levels (ties, halves) and arbitrary values."""
    rng = np.random.default_rng(2)
    for n in list(range(1, 12)) + [40, 41, 97]:
        for values in (rng.integers(0, 256, n).astype(float), rng.normal(100.0, 30.0, n)):
            assert _median(values) == np.median(values), values


def test_regions_labelled_in_the_box_are_the_whole_images():
    """vision/components.py labels only the box around the set pixels (at an even corner): the
    regions, their order, statistics and centroids (to the bit) are those of labelling the whole
    image, set pixels at odd and even offsets and on the borders."""
    rng = np.random.default_rng(4)
    for _ in range(300):
        mask = np.zeros((int(rng.integers(5, 40)), int(rng.integers(5, 40))), np.uint8)
        for _ in range(int(rng.integers(1, 6))):
            v, u = int(rng.integers(0, mask.shape[0])), int(rng.integers(0, mask.shape[1]))
            mask[v:v + int(rng.integers(1, 4)), u:u + int(rng.integers(1, 4))] = 255
        n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
        found = regions(mask, margin=int(rng.integers(0, 4)))
        assert found.stats.tolist() == stats[1:].tolist()
        assert found.centroids.tolist() == centroids[1:].tolist()
        for k, (x, y, w, h, _) in enumerate(stats[1:], start=1):
            assert np.array_equal(found.window(k, x, y, x + w, y + h), labels[y:y + h, x:x + w] == k)


def test_opencv_runs_in_one_thread_in_any_process_that_imports_surgisim():
    """surgisim/__init__.py says why; a process that
    reaches OpenCV through features/ alone is one too. (On a one-core machine OpenCV starts at one
    thread and this cannot tell.)"""
    code = "import cv2; n = cv2.getNumThreads(); import surgisim.features.bounding_box; print(n, cv2.getNumThreads())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    before, after = map(int, out.stdout.split())
    assert after == 1, (before, after)
