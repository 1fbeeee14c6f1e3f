"""aseleaf.config: read_toml, parse_config (defaults, every error path, stages), round trips,
load_config's paths, sheet_problems and RunConfig.build."""

from __future__ import annotations

import math

import pytest

from aseleaf.config import (
    DEFAULTS,
    STAGE_KEYS,
    RunConfig,
    load_config,
    parse_config,
    read_toml,
    sheet_problems,
)
from aseleaf.errors import InputError

METRIC = {"sqrt_gxx": "1 - y/30"}
SHEET = {"nx": 8, "ny": 3, "period": 7.0}


def _data(**sections):
    """A valid config dict: a small strip, its metric, and ``sections`` on top."""
    return {"sheet": dict(SHEET), "metric": dict(METRIC), **sections}


def _error(data, **kw) -> str:
    with pytest.raises(InputError) as info:
        parse_config(data, **kw)
    return str(info.value)


def _problems(data, **kw) -> list[str]:
    """The problems parse_config lists: one as "invalid config: P", several one a line."""
    msg = _error(data, **kw)
    if msg.startswith("invalid config: "):
        assert "\n" not in msg
        return [msg.removeprefix("invalid config: ")]
    head, *lines = msg.splitlines()
    assert head == f"invalid config, {len(lines)} problems:" and len(lines) > 1
    assert all(line.startswith("  - ") for line in lines)
    return [line.removeprefix("  - ") for line in lines]


# --- read_toml ------------------------------------------------------------------------------

def test_read_toml_gives_the_tables(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text('[sheet]\nnx = 5\n[metric]\nsqrt_gxx = "1"\n[[stage]]\nfmax = 1e-5\n')
    assert read_toml(p) == {"sheet": {"nx": 5}, "metric": {"sqrt_gxx": "1"},
                            "stage": [{"fmax": 1e-5}]}


@pytest.mark.parametrize("what", ["config", "sweep"])
def test_read_toml_names_a_missing_file_by_what_it_is(tmp_path, what):
    p = tmp_path / "nope.toml"
    with pytest.raises(InputError) as info:
        read_toml(p, what=what)
    assert str(info.value) == f"no such {what} file: {str(p)!r}"


@pytest.mark.parametrize("make, words", [
    (lambda p: p.mkdir(), "cannot read config "),
    (lambda p: p.write_bytes(b"[sheet]\nnx = \xff\xfe\n"), "cannot read config "),
    (lambda p: p.write_text("[sheet\nnx = 3\n"), " is not valid TOML: "),
    (lambda p: p.write_text("nx = 3\nnx = 4\n"), " is not valid TOML: "),
])
def test_read_toml_refuses_unreadable_and_invalid_files(tmp_path, make, words):
    p = tmp_path / "bad.toml"
    make(p)
    with pytest.raises(InputError) as info:
        read_toml(p)
    assert words in str(info.value) and repr(str(p)) in str(info.value)


# --- defaults and the keys of each section --------------------------------------------------

def test_a_config_of_a_metric_alone_takes_every_default():
    cfg = parse_config({"metric": {"sqrt_gxx": "1"}})
    assert cfg.sheet == {"geometry": "strip", "nx": 200, "ny": 12, "layers": 2, "period": None,
                         "origin": "center", "a": 1.0, "K": 1.0}
    assert cfg.relax == {"optimizer": "LeafLBFGS", "fmax": 1e-4, "steps": 100_000,
                         "free_period": False, "initial": "flat", "seed": 0, "noise": 1e-3,
                         "maxstep": None, "traj_interval": 100, "checkpoint_interval": 500,
                         "checkpoint_seconds": 300.0, "escape": False}
    assert cfg.metric == {"kind": "expression", "sqrt_gxx": "1"}
    assert (cfg.start, cfg.contact, cfg.stages) == ({}, None, [])
    assert cfg.todict() == {"sheet": cfg.sheet, "metric": cfg.metric, "relax": cfg.relax}


def test_parsing_leaves_the_defaults_and_the_given_dict_alone():
    before = {k: dict(v) for k, v in DEFAULTS.items()}
    data = _data(relax={"initial": "x.traj", "steps": 3})
    cfg = parse_config(data, base=None, files=False)
    cfg.relax["steps"] = 99
    assert DEFAULTS == before
    assert data["relax"] == {"initial": "x.traj", "steps": 3} and cfg.source is data


@pytest.mark.parametrize("escape", [True, False])
def test_relax_escape_is_a_bool(escape):
    assert parse_config(_data(relax={"escape": escape})).relax["escape"] is escape


@pytest.mark.parametrize("value", [1, 0, "true", 1.0])
def test_relax_escape_must_be_true_or_false(value):
    assert _error(_data(relax={"escape": value})) == (
        f"invalid config: relax.escape = {value!r} should be true or false")


def test_escape_is_relaxs_alone_not_a_stages():
    msg = _error(_data(stage=[{"escape": True}]))
    assert msg == ("invalid config: stage 1: unknown key escape; a [[stage]] takes "
                   f"{', '.join(STAGE_KEYS)} (the other keys are [relax]'s)")


@pytest.mark.parametrize("section, value, expected", [
    ("sheet", 3, "[sheet] must be a table, got 3"),
    ("relax", [1, 2], "[relax] must be a table, got [1, 2]"),
    ("metric", "1 - y", "[metric] must be a table, got '1 - y'"),
    ("start", [1], "[start] must be a table of the start's options, got [1]"),
    ("contact", 2.0, "[contact] must be a table of radius, stiffness, exclusion, skin, "
                     "got 2.0"),
    ("stage", {"fmax": 1e-3}, "stage must be an array of tables ([[stage]]), got "
                              "{'fmax': 0.001}"),
    ("stage", [{"fmax": 1e-3}, 3], "stage must be an array of tables ([[stage]]), got "
                                   "[{'fmax': 0.001}, 3]"),
    ("sweep", {}, "unknown section [sweep]; valid sections are [sheet], [metric], [relax], "
                  "[start], [contact], [[stage]]"),
])
def test_a_section_of_the_wrong_shape_is_named(section, value, expected):
    assert _error(_data(**{section: value})) == f"invalid config: {expected}"


@pytest.mark.parametrize("section, key, valid", [
    ("sheet", "width", "K, a, geometry, layers, nx, ny, origin, period"),
    ("relax", "tol", "checkpoint_interval, checkpoint_seconds, escape, fmax, free_period, "
                     "initial, maxstep, noise, optimizer, seed, steps, traj_interval"),
])
def test_an_unknown_key_lists_the_valid_ones(section, key, valid):
    data = _data()
    data.setdefault(section, {})[key] = 1
    assert _error(data) == f"invalid config: unknown key {section}.{key}; valid keys are {valid}"


@pytest.mark.parametrize("section, key, value, kind", [
    ("sheet", "nx", 8.0, "an integer"),
    ("sheet", "nx", True, "an integer"),
    ("sheet", "period", "7", "a number"),
    ("sheet", "period", False, "a number"),
    ("sheet", "geometry", 1, "a string"),
    ("sheet", "K", None, "a number"),
    ("relax", "steps", None, "an integer"),
    ("relax", "seed", 1.5, "an integer"),
    ("relax", "fmax", "1e-4", "a number"),
    ("relax", "free_period", 1, "true or false"),
    ("relax", "initial", ["flat"], "a string"),
])
def test_a_value_of_the_wrong_type_says_which_type(section, key, value, kind):
    data = _data()
    data.setdefault(section, {})[key] = value
    assert _problems(data) == [f"{section}.{key} = {value!r} should be {kind}"]


def test_an_optimizer_that_is_not_a_string_is_no_known_optimizer_either():
    found = _problems(_data(relax={"optimizer": 3}))
    assert found[0] == "relax.optimizer = 3 should be a string"
    assert found[1].startswith("relax.optimizer: unknown optimizer 3; valid optimizers are ")
    assert len(found) == 2


@pytest.mark.parametrize("key", ["period", "maxstep", "checkpoint_seconds"])
def test_none_means_not_set_for_the_optional_keys(key):
    section = "sheet" if key == "period" else "relax"
    cfg = parse_config(_data(**{section: {key: None}}))
    assert getattr(cfg, section)[key] is None


@pytest.mark.parametrize("K", [0.0, -1.0, math.inf, math.nan])
def test_sheet_K_must_be_positive(K):
    assert _error(_data(sheet={**SHEET, "K": K})) == (
        f"invalid config: sheet.K = {K!r} must be a positive number")


def test_sheet_problems_come_from_sheetspec_with_a_prefix():
    assert _error(_data(sheet={**SHEET, "geometry": "disc"})) == (
        "invalid config: sheet: geometry must be one of strip, cylinder, got 'disc'")
    # a cylinder takes no period (an x-periodic strip's)
    assert _error(_data(sheet={"geometry": "cylinder", "period": 4.0})) == (
        "invalid config: sheet: a cylinder closes on itself; it takes no period")


# --- [relax] values -------------------------------------------------------------------------

@pytest.mark.parametrize("key, value, expected", [
    ("fmax", 0.0, "relax.fmax = 0.0 must be a positive number"),
    ("fmax", math.inf, "relax.fmax = inf must be a positive number"),
    ("maxstep", -0.1, "relax.maxstep = -0.1 must be a positive number"),
    ("maxstep", math.nan, "relax.maxstep = nan must be a positive number"),
    ("checkpoint_seconds", 0, "relax.checkpoint_seconds = 0 must be a positive number"),
    ("noise", -1e-3, "relax.noise = -0.001 must be a number ≥ 0"),
    ("steps", -1, "relax.steps = -1 must be ≥ 0"),
    ("traj_interval", 0, "relax.traj_interval = 0 must be ≥ 1"),
    ("checkpoint_interval", -5, "relax.checkpoint_interval = -5 must be ≥ 1"),
    ("initial", "spiral", "relax.initial = 'spiral'; valid starts are current, flat, "
                          "analytic, taper, waves, elastica, refine or a .traj path"),
    ("optimizer", "Adam", "relax.optimizer: unknown optimizer 'Adam'; valid optimizers are "),
])
def test_bad_relax_values_name_the_value_and_what_is_valid(key, value, expected):
    (found,) = _problems(_data(relax={key: value}))
    assert found.startswith(expected) if key == "optimizer" else found == expected


@pytest.mark.parametrize("key, value", [("noise", 0.0), ("noise", 0), ("steps", 0),
                                        ("traj_interval", 1), ("fmax", 1), ("maxstep", 0.05),
                                        ("initial", "current")])
def test_the_edges_of_the_valid_relax_values(key, value):
    assert parse_config(_data(relax={key: value})).relax[key] == value


def test_free_period_needs_an_x_periodic_strip():
    data = _data(relax={"free_period": True})
    assert parse_config(data).relax["free_period"] is True
    del data["sheet"]["period"]
    assert _error(data) == ("invalid config: relax.free_period = true needs sheet.period "
                            "(an x-periodic strip)")


def test_several_problems_are_listed_one_a_line_in_order():
    assert _problems({"sheet": {"nx": 2, "K": -1.0}, "relax": {"steps": -1, "escape": "no"},
                      "bogus": {}}) == [
        "unknown section [bogus]; valid sections are [sheet], [metric], [relax], [start], "
        "[contact], [[stage]]",
        "relax.escape = 'no' should be true or false",
        "sheet: nx must be an integer ≥ 3, got 2",
        "sheet.K = -1.0 must be a positive number",
        "relax.steps = -1 must be ≥ 0",
        'the [metric] section is required, e.g. sqrt_gxx = "1 - y/63.66"',
    ]


def test_a_bad_metric_is_prefixed_and_a_good_one_normalised():
    assert parse_config(_data(metric={"kind": "linear", "R": 30})).metric["kind"] == "linear"
    msg = _error(_data(metric={"kind": "spiral"}))
    assert msg.startswith("invalid config: metric: ") and "'spiral'" in msg


# --- relax.initial trajectories -------------------------------------------------------------

@pytest.fixture(scope="module")
def start_traj(tmp_path_factory):
    """An aseleaf trajectory of an 8 × 3 × 2 strip (one frame)."""
    from ase.io import write

    import aseleaf

    path = tmp_path_factory.mktemp("initial") / "start.traj"
    at = aseleaf.strip(8, 3, "1 - y/30", period=7.0)
    at.get_potential_energy()
    write(path, at)
    return path


def test_a_relative_initial_trajectory_is_taken_from_base(start_traj):
    cfg = parse_config(_data(relax={"initial": "start.traj"}), base=start_traj.parent)
    assert cfg.relax["initial"] == str(start_traj.resolve())
    assert cfg.source["relax"]["initial"] == "start.traj"


def test_load_config_takes_paths_from_the_configs_folder(start_traj):
    cfg_path = start_traj.parent / "sub" / "run.toml"
    cfg_path.parent.mkdir(exist_ok=True)
    cfg_path.write_text('[sheet]\nnx = 8\nny = 3\nperiod = 7.0\n[metric]\nsqrt_gxx = "1"\n'
                        '[relax]\ninitial = "../start.traj"\n')
    assert load_config(cfg_path).relax["initial"] == str(start_traj.resolve())


def test_an_initial_trajectory_is_checked_only_with_files(tmp_path):
    data = _data(relax={"initial": "gone.traj"})
    assert parse_config(data, base=tmp_path, files=False).relax["initial"] == str(
        (tmp_path / "gone.traj").resolve())
    assert _error(data, base=tmp_path) == (
        f"invalid config: relax.initial = 'gone.traj': no such trajectory file: "
        f"{str((tmp_path / 'gone.traj').resolve())!r}")


def test_an_initial_trajectory_of_another_size_is_refused(start_traj):
    data = {"sheet": {"nx": 10, "ny": 3, "layers": 3}, "metric": METRIC,
            "relax": {"initial": str(start_traj)}}
    assert _error(data) == (f"invalid config: relax.initial = {str(start_traj)!r} holds 48 "
                            "atoms; this sheet has 90 (10 × 3 × 3)")
    data["sheet"] = dict(SHEET)
    assert parse_config(data).relax["initial"] == str(start_traj)


def test_an_initial_trajectory_not_written_by_aseleaf_is_refused(tmp_path):
    from ase import Atoms
    from ase.calculators.singlepoint import SinglePointCalculator
    from ase.io import write

    at = Atoms("H2", positions=[[0, 0, 0], [0, 0, 1]])
    at.calc = SinglePointCalculator(at, energy=1.0)
    write(tmp_path / "h2.traj", at)
    msg = _error(_data(relax={"initial": "h2.traj"}), base=tmp_path)
    assert msg.startswith("invalid config: relax.initial = 'h2.traj': ")
    assert msg.endswith("was not written by aseleaf: its frames carry no LeafCalculator sheet "
                        "and metric")


# --- [[stage]] ------------------------------------------------------------------------------

def test_stages_take_relaxs_values_for_the_keys_they_do_not_set():
    cfg = parse_config(_data(relax={"optimizer": "FIRE", "fmax": 1e-3, "maxstep": 0.1},
                             stage=[{"name": "deep", "optimizer": "LBFGS"}, {"fmax": 1e-5}]))
    assert cfg.stages == [
        {"name": "deep", "optimizer": "LBFGS", "fmax": 1e-3, "steps": 100_000, "maxstep": 0.1,
         "traj_interval": 100},
        {"optimizer": "FIRE", "fmax": 1e-5, "steps": 100_000, "maxstep": 0.1,
         "traj_interval": 100}]
    assert cfg.todict()["stage"] == cfg.stages


@pytest.mark.parametrize("stage, expected", [
    ({"seed": 1}, "stage 1: unknown key seed; a [[stage]] takes name, optimizer, fmax, steps, "
                  "maxstep, traj_interval (the other keys are [relax]'s)"),
    ({"name": "a", "steps": 1.5}, "stage 1 ('a'): steps = 1.5 should be an integer"),
    ({"fmax": -1.0}, "stage 1: fmax = -1.0 must be a positive number"),
    ({"traj_interval": 0}, "stage 1: traj_interval = 0 must be ≥ 1"),
    ({"name": "x", "optimizer": "Adam"}, "stage 1 ('x'): optimizer: unknown optimizer 'Adam'"),
    ({"name": "2deep"}, "stage 1 ('2deep'): name '2deep' must be a new identifier (it prefixes "
                        "the keys that record the stage, e.g. deep_energy)"),
    ({"name": 3}, "stage 1 (3): name = 3 should be a string"),
])
def test_a_bad_stage_is_named_by_number_and_name(stage, expected):
    (found,) = _problems(_data(stage=[stage]))
    assert found.startswith(expected)


def test_stage_names_must_differ_and_only_the_stage_that_sets_a_key_is_blamed():
    assert _problems(_data(relax={"fmax": -1.0}, stage=[{"name": "a"}, {"name": "a", "steps": 5},
                                                        {"fmax": 1e-3}])) == [
        "relax.fmax = -1.0 must be a positive number",
        "stage 2 ('a'): name 'a' must be a new identifier (it prefixes the keys that record the "
        "stage, e.g. deep_energy)"]


# --- round trips ----------------------------------------------------------------------------

ROUND_TRIPS = [
    {"metric": {"sqrt_gxx": "1"}},
    _data(relax={"optimizer": "FIRE", "escape": True, "maxstep": 0.2, "seed": 4},
          stage=[{"name": "shallow", "optimizer": "LBFGS", "steps": 50}, {"fmax": 1e-6}]),
    _data(contact={}, relax={"initial": "current", "checkpoint_seconds": None}),
    {"sheet": {"geometry": "cylinder", "nx": 24, "ny": 4, "origin": "edge", "a": 0.5},
     "metric": {"kind": "inverse", "k": 0.1}, "contact": {"stiffness": 2.0}},
    {"sheet": {"nx": 40, "ny": 6, "period": 30.0, "origin": "edge"},
     "metric": {"sqrt_gxx": "0.7*exp(-y/4) + 0.3*exp(-y/12)"},
     "relax": {"initial": "waves", "steps": 0},
     "start": {"modes": [[3, 0.7, 4.0], [1, 0.3, 12.0]]}},
]


@pytest.mark.parametrize("data", ROUND_TRIPS)
def test_parse_todict_parse_gives_the_same_config(data):
    first = parse_config(data)
    again = parse_config(first.todict())
    for part in ("sheet", "metric", "relax", "start", "contact", "stages"):
        assert getattr(again, part) == getattr(first, part), part
    assert again.todict() == first.todict()
    for section, given in data.items():
        if section in ("sheet", "relax"):
            assert {k: getattr(first, section)[k] for k in given} == given


def test_todict_omits_only_the_empty_optional_sections():
    cfg = parse_config(ROUND_TRIPS[3])
    assert set(cfg.todict()) == {"sheet", "metric", "relax", "contact"}
    assert cfg.todict()["contact"] == {"radius": 0.5, "stiffness": 2.0, "exclusion": 2.0,
                                       "skin": 0.25}


# --- sheet_problems and build ---------------------------------------------------------------

@pytest.mark.parametrize("data, words", [
    (_data(), None),
    ({"sheet": {"nx": 10, "ny": 30}, "metric": {"sqrt_gxx": "1 - y/10"}},
     "at material row y = "),
])
def test_sheet_problems_says_whether_the_metric_holds_on_the_sheet(data, words):
    cfg = parse_config(data)
    found = sheet_problems(cfg)
    if words is None:
        assert found == []
    else:
        assert len(found) == 1 and found[0].startswith("metric: ") and words in found[0]
        with pytest.raises(InputError):
            cfg.build()


@pytest.mark.parametrize("data, n, pbc", [
    (_data(sheet={**SHEET, "K": 2.5}), 8 * 3 * 2, [True, False, False]),
    ({"sheet": {"geometry": "cylinder", "nx": 12, "ny": 3, "layers": 3, "origin": "edge"},
      "metric": {"sqrt_gxx": "1"}}, 12 * 3 * 3, [False, False, False]),
])
def test_build_gives_the_ideal_sheet_of_the_config(data, n, pbc):
    cfg = parse_config(data)
    at = cfg.build()
    assert len(at) == n and list(at.pbc) == pbc
    assert at.calc.parameters["K"] == cfg.sheet["K"]
    assert at.calc.parameters["metric"] == cfg.metric
    assert at.calc.parameters["sheet"] == {k: v for k, v in cfg.sheet.items() if k != "K"}


def test_runconfig_defaults():
    cfg = RunConfig(sheet={}, metric={}, relax={})
    assert (cfg.start, cfg.source, cfg.contact, cfg.stages) == ({}, {}, None, [])
