"""make bench's output: every key, one entry per scenario with both renderers, gl's loop also with its
render process of its own (no timing thresholds here)."""
import json

from surgisim.bench import benchmark, write_results


def test_bench_writes_every_key(tmp_path):
    result = benchmark("laparoscope_centering", duration=0.5)
    write_results([result], tmp_path / "bench.json")
    written = json.loads((tmp_path / "bench.json").read_text())
    entry = written["results"][0]
    assert entry["scenario"] == "laparoscope_centering"
    renderers = ["tiny"] + (["gl"] if "skipped" not in entry["gl"] else [])
    for renderer in renderers:
        for key in ("render_only_ms_per_frame", "loop_ms_per_frame", "overhead_ratio", "realtime_factor"):
            assert entry[renderer][key] > 0
    assert ("gl_speedup" in entry) == ("gl" in renderers)
    if "gl" in renderers:    # gl's loop again, drawn in a render process of its own
        own = entry["gl_own_process"]
        assert own["frames"] == entry["gl"]["frames"] and own["loop_ms_per_frame"] > 0 and own["overhead_ratio"] > 0
    assert len({entry[renderer]["frames"] for renderer in renderers}) == 1   # the same run with either
    assert written["machine"]["cpus"] >= 1 and written["machine"]["gl"]
