"""Fuzzing the scenario loader with mutants of every bundled scenario (scenarios/*.toml).

Each mutant is a bundled scenario's tables (read with tomllib) changed by one to three mutations,
written back as TOML: a value replaced by one of the wrong type (string, boolean, date, table,
array), a non-finite, out-of-range, tiny or huge number (floats and integers past a float's range),
an empty or a longer or shorter array, another data file, a folder, a device or a class name; a
key or a table deleted; an unknown key (names with a newline among them) or a table of another
scenario added; a number scaled; the task replaced by an unknown name, another task's or a
non-string. Other mutants are a scenario's bytes with invalid UTF-8 inserted. Asserted: `load`
returns a Scenario or raises a ScenarioError whose message is one line naming the file, never
another exception; a file that is not UTF-8 never loads. Derandomized: every run of the suite
loads the same 1,200 mutants (110 of the tables and 10 of the bytes per bundled scenario).

Then 20 short runs of mutants that load (numbers of the bundled scenarios scaled by 0.8-1.25, kept
where the loader accepts them), as the command line runs them: they end with exit 0 or 1 (the
[expect] criteria held or not), never an error or a traceback.
"""
import copy
import datetime
import fractions
import math
import random
import re
import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surgisim.cli import main
from surgisim.errors import ScenarioError
from surgisim.scenario import Scenario, load, scenario_dir
from surgisim.tasks import TASKS

SCENARIOS = sorted(scenario_dir().glob("*.toml"))
DOCS = {p.stem: tomllib.loads(p.read_text()) for p in SCENARIOS}
#: Per bundled scenario: mutants of its tables, and of its bytes.
TABLE_CASES, BYTE_CASES = 110, 10
#: The same examples at every run, no deadline (nothing here is timed) and no example database.
FUZZ = dict(deadline=None, derandomize=True, database=None)


# --- a small TOML writer: the mutants' tables back to text ---------------------------------------
def _string(text: str) -> str:
    escaped = "".join("\\" + c if c in '"\\' else f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F else c
                      for c in text)
    return f'"{escaped}"'


def _key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _string(key)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (datetime.date, datetime.time)):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(map(_value, v)) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def dumps(doc: dict) -> str:
    """TOML text that tomllib reads back as doc: its tables as [table], everything else inline."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for name, table in doc.items():
        if isinstance(table, dict):
            lines += ["", f"[{_key(name)}]"] + [f"{_key(k)} = {_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


# --- mutations -------------------------------------------------------------------------------------
def _places(value, at=()):
    """The path (keys and indices) to every value inside value, tables and arrays included."""
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for k, v in items:
        yield at + (k,)
        yield from _places(v, at + (k,))


def _parent(doc, place):
    for k in place[:-1]:
        doc = doc[k]
    return doc


def _get(doc, place):
    return _parent(doc, place)[place[-1]]


KNOWN_KEYS = sorted({k for doc in DOCS.values() for place in _places(doc) for k in place if isinstance(k, str)})
TABLES = [(name, table) for doc in DOCS.values() for name, table in doc.items() if isinstance(table, dict)]
HUGE = [1e308, -1e308, 1e300, 2**63 - 1, -2**63, 10**30, -10**400, 10**400]
#: Numbers at the edges: not finite, tiny (a rate whose period overflows), huge, of a float or an integer.
EXTREMES = [math.nan, math.inf, -math.inf, 0, 0.0, -1, 5e-324, 1e-300] + HUGE
ODD = EXTREMES + [-1.0, -0.5, 1, 3, True, False, "", "x", "1.0", "nan", [], {},
       [[]], [1, "a"], {"a": 1}, datetime.date(2024, 1, 1), datetime.time(12, 30),
       datetime.datetime(2024, 1, 1, 12, 0, tzinfo=datetime.timezone.utc)]
#: Strings for the keys that name a file or a class: other data files, folders, devices, no such user.
NAMES = ["phantoms/liver.obj", "phantoms/heart_texture.png", "robots/laser_instrument.urdf",
         "robots/flexible_endoscope.urdf", "scenarios/visp_four_points.toml", "phantoms", ".", "/", "/dev/null",
         "~", "~no-such-user/x.obj", "a\x00b", "surgisim.control.ibvs:PointIBVS",
         "surgisim.vision.spots:SpotPerception", "collections:OrderedDict", "math:pi", "surgisim.control.ibvs:X",
         "no_such_module:X", ":", "..:X", "surgisim:"]
_text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
_scalar = st.one_of(st.sampled_from(ODD), st.sampled_from(NAMES), st.floats(), st.integers(), _text, st.booleans())
_any = st.recursive(_scalar, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(_text, inner, max_size=3),
                    max_leaves=8)
_key_name = st.sampled_from(KNOWN_KEYS) | st.sampled_from(["", " ", "a\nb", "camera.fx", "[run]", "é"]) | _text


def _scaled(old, factor: float):
    """old * factor; an integer stays one (rounded, exact at any size)."""
    return old * factor if isinstance(old, float) else round(fractions.Fraction(old) * fractions.Fraction(factor))


def _bad_value(draw, old):
    """A value to put in place of old: of another kind, or old's own kind gone wrong."""
    options = [_any, st.sampled_from(ODD)]
    if isinstance(old, (int, float)) and not isinstance(old, bool):
        options.append(st.sampled_from([-old, _scaled(old, 1e6), _scaled(old, 1e-6), old + 1, old - 1, str(old),
                                        [old]]))
    if isinstance(old, str):
        options.append(st.sampled_from(NAMES))
    if isinstance(old, list):
        options.append(st.sampled_from([[], old[:-1], old + old[-1:], old * 2, [old]] if old else [[0.0], [[]]]))
        if old:
            options.append(st.builds(lambda i, v: old[:i] + [v] + old[i + 1:], st.integers(0, len(old) - 1),
                                     st.sampled_from(ODD) | _scalar))
    return draw(st.one_of(options))


def replace(draw, doc):
    places = list(_places(doc))
    place = draw(st.sampled_from(places))
    _parent(doc, place)[place[-1]] = _bad_value(draw, _get(doc, place))


def delete(draw, doc):
    place = draw(st.sampled_from(list(_places(doc))))
    del _parent(doc, place)[place[-1]]


def add_key(draw, doc):
    tables = [()] + [p for p in _places(doc) if isinstance(_get(doc, p), dict)]
    place = draw(st.sampled_from(tables))
    table = _get(doc, place) if place else doc
    table[draw(_key_name)] = draw(_any)


def add_table(draw, doc):
    name, table = draw(st.sampled_from(TABLES))
    doc[draw(st.sampled_from([name, name + "s", name.upper(), "extra"]))] = copy.deepcopy(table)


def scale(draw, doc):
    numbers = [p for p in _places(doc) if type(_get(doc, p)) in (int, float)]
    if numbers:
        place = draw(st.sampled_from(numbers))
        factor = draw(st.sampled_from([-1, 0, 1e-3, 0.5, 0.9, 1.1, 2, 10, 1e3, 1e9]))
        _parent(doc, place)[place[-1]] = _scaled(_get(doc, place), factor)


def extreme(draw, doc):
    numbers = [p for p in _places(doc) if type(_get(doc, p)) in (int, float)]
    if numbers:
        place = draw(st.sampled_from(numbers))
        _parent(doc, place)[place[-1]] = draw(st.sampled_from(EXTREMES))


def retask(draw, doc):
    doc["task"] = draw(st.sampled_from(list(TASKS)) | st.sampled_from(["", "Centering", "centring", "none"])
                       | _scalar)


MUTATIONS = (replace, replace, extreme, extreme, delete, add_key, add_table, scale, scale, retask)


@st.composite
def mutants(draw, doc: dict) -> dict:
    """doc changed by one to three mutations."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 3))):
        if not doc:
            break
        draw(st.sampled_from(MUTATIONS))(draw, doc)
    return doc


def outcome(path) -> Scenario | str:
    """The scenario at path, or the message of the ScenarioError it raises, checked to be one line
    naming the file. Any other exception propagates."""
    try:
        return load(str(path))
    except ScenarioError as exc:
        message = str(exc)
        assert "\n" not in message and str(path) in message, message
        return message


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@pytest.mark.parametrize("source", SCENARIOS, ids=lambda p: p.stem)
def test_the_writer_round_trips_every_bundled_scenario(source):
    assert tomllib.loads(dumps(DOCS[source.stem])) == DOCS[source.stem]


@pytest.mark.parametrize("source", SCENARIOS, ids=lambda p: p.stem)
def test_mutated_tables_load_or_fail_in_one_line(source, folder):
    path, loaded = folder / source.name, []

    @settings(max_examples=TABLE_CASES, **FUZZ)
    @given(mutants(DOCS[source.stem]))
    def check(doc):
        path.write_text(dumps(doc), encoding="utf-8")
        result = outcome(path)
        loaded.append(isinstance(result, Scenario))

    check()
    assert any(loaded)   # some mutants get past the keys' checks to the task's cross-key ones


INVALID_UTF8 = [b"\xff", b"\xfe\xff", b"\x80", b"\xc3\x28", b"\xe2\x82", b"\xed\xa0\x80", b"\xc0\xaf",
                b"\xf8\x88\x80\x80\x80"]


@pytest.mark.parametrize("source", SCENARIOS, ids=lambda p: p.stem)
def test_bytes_that_are_not_utf8_fail_in_one_line(source, folder):
    raw, path = source.read_bytes(), folder / source.name

    @settings(max_examples=BYTE_CASES, **FUZZ)
    @given(st.integers(0, len(raw)), st.sampled_from(INVALID_UTF8))
    def check(at, bad):
        path.write_bytes(raw[:at] + bad + raw[at:])
        assert "expected a TOML scenario file (UTF-8 text)" in outcome(path)

    check()


# --- short runs of mutants that load --------------------------------------------------------------
RUNS_PER_SCENARIO = 2
RUN_S = 0.2


def perturbed(doc: dict, rng: random.Random) -> dict:
    """doc with three of its tables' numbers (or numbers in arrays) scaled by 0.8-1.25, integers rounded."""
    doc = copy.deepcopy(doc)
    numbers = [p for p in _places(doc) if type(_get(doc, p)) in (int, float) and p[0] not in ("expect", "sequence")]
    for place in rng.sample(numbers, min(3, len(numbers))):
        factor = math.exp(rng.uniform(math.log(0.8), math.log(1.25)))
        _parent(doc, place)[place[-1]] = _scaled(_get(doc, place), factor)
    return doc


def loading_mutant(source, k: int, path):
    """The k-th perturbed mutant of the scenario that loads, written at path (the first of up to 50 tries)."""
    rng = random.Random(f"{source.stem}:{k}")
    for _ in range(50):
        path.write_text(dumps(perturbed(DOCS[source.stem], rng)), encoding="utf-8")
        result = outcome(path)
        if isinstance(result, Scenario):
            return result
    pytest.fail(f"no perturbed mutant of {source.name} loads in 50 tries")


@pytest.mark.parametrize("k", range(RUNS_PER_SCENARIO))
@pytest.mark.parametrize("source", SCENARIOS, ids=lambda p: p.stem)
def test_a_mutant_that_loads_runs_to_exit_0_or_1(source, k, tmp_path, capsys):
    path = tmp_path / source.name
    scenario = loading_mutant(source, k, path)
    short = ["--duration", str(RUN_S)] if "run" in scenario.sections else []   # closed-form tasks have no [run]
    code = main(["run", str(path), "--no-record", *short])
    assert code in (0, 1), capsys.readouterr().err
