"""Where scenarios and their files are found (surgisim/data.py): a bare name is a bundled scenario,
a path needs .toml or a folder; a scenario file's relative paths resolve against its own folder,
then the bundled data; --set paths against the current directory, then the bundled data."""
import shutil

import pytest

from surgisim import ROOT, data
from surgisim.cli import main
from surgisim.scenario import ScenarioError, load, scenario_dir

BINARY = b"\x7fELF\x02\x01\x01\x00\xff\xfe\x00\x00"   # e.g. a compiled program named like a scenario


def one_line_error(*args) -> str:
    with pytest.raises(ScenarioError) as info:
        load(*args)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_in_a_checkout_the_data_are_the_top_level_folders():
    assert data.root().resolve() == ROOT and scenario_dir() == data.root() / "scenarios"


def test_a_bare_name_is_a_bundled_scenario_whatever_the_current_folder_holds(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "visp_four_points").write_bytes(BINARY)
    (tmp_path / "laparoscope_centering").write_text("not a scenario")
    assert load("visp_four_points").source == str(scenario_dir() / "visp_four_points.toml")
    assert load("laparoscope_centering").source == str(scenario_dir() / "laparoscope_centering.toml")


def test_a_binary_file_given_as_a_path_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "visp_four_points").write_bytes(BINARY)
    assert main(["run", "./visp_four_points", "--no-record"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "visp_four_points: expected a TOML scenario file (UTF-8 text)" in err[0], err


def test_a_path_needs_toml_or_a_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine").write_text((scenario_dir() / "laparoscope_centering.toml").read_text())
    message = one_line_error("mine")
    assert "no scenario named 'mine'" in message and "./mine.toml" in message
    assert load("./mine").name == "mine"
    assert "no such scenario file" in one_line_error("elsewhere/mine")
    assert "no such scenario file" in one_line_error("missing.toml")
    (tmp_path / "folder.toml").mkdir()
    assert "expected a scenario file (.toml), got a folder" in one_line_error("folder.toml")


def test_an_unknown_name_lists_the_bundled_scenarios():
    message = one_line_error("no_such_scenario")
    names = sorted(p.stem for p in scenario_dir().glob("*.toml"))
    assert len(names) >= 10 and f"available: {', '.join(names)}" in message


def test_a_user_scenario_finds_files_next_to_it_before_the_bundled_ones(tmp_path, monkeypatch, make_sim):
    """A scenario in its own folder with its own mesh (and its own copy of phantoms/..., which wins
    over the bundled file of that name); loaded from another folder; the simulation loads the mesh."""
    experiment = tmp_path / "experiment"
    (experiment / "phantoms").mkdir(parents=True)
    shutil.copy(ROOT / "phantoms" / "liver.obj", experiment / "my_liver.obj")
    shutil.copy(ROOT / "phantoms" / "liver.mtl", experiment / "liver.mtl")
    shutil.copy(ROOT / "phantoms" / "cavity_texture.png", experiment / "phantoms" / "liver_texture.png")
    text = (scenario_dir() / "laparoscope_centering.toml").read_text()
    assert 'organ_mesh = "phantoms/liver.obj"' in text and 'organ_texture = "phantoms/liver_texture.png"' in text
    scenario = experiment / "mine.toml"
    scenario.write_text(text.replace('organ_mesh = "phantoms/liver.obj"', 'organ_mesh = "my_liver.obj"'))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)

    sc = load("../experiment/mine.toml")
    assert sc.phantom.organ_mesh == str(experiment / "my_liver.obj")
    assert sc.phantom.organ_texture == str(experiment / "phantoms" / "liver_texture.png")   # its own folder first
    assert sc.phantom.cavity_mesh == str(data.root() / "phantoms" / "cavity.obj")          # then the bundled data
    assert sc.robot.urdf == str(data.root() / "robots" / "laparoscope_holder.urdf")
    sim = make_sim(str(scenario))
    sim.step()

    (experiment / "my_liver.obj").unlink()
    message = one_line_error(str(scenario))
    assert message.startswith(str(scenario)) and "phantom.organ_mesh: file not found: 'my_liver.obj'" in message
    assert str(experiment / "my_liver.obj") in message and str(data.root() / "my_liver.obj") in message


def test_set_paths_are_relative_to_the_current_folder_then_the_bundled_data(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shutil.copy(ROOT / "phantoms" / "breathing_profile.csv", tmp_path / "mine.csv")
    sc = load("breathing_laparoscope", ("motion.profile='mine.csv'",))
    assert sc.motion.profile == str(tmp_path / "mine.csv")
    sc = load("breathing_laparoscope", ("motion.profile='phantoms/breathing_profile.csv'",))
    assert sc.motion.profile == str(data.root() / "phantoms" / "breathing_profile.csv")
    message = one_line_error("breathing_laparoscope", ("motion.profile='no_such.csv'",))
    assert "motion.profile: file not found: 'no_such.csv'" in message and str(tmp_path / "no_such.csv") in message
