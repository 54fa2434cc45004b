"""Config validation: every bad input gives one line naming the file and the key, and a non-zero exit."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

import underact_cli as ua
from underact_cli.config.experiment import load_config
from underact_cli.config.yaml_input import apply_override, parse_yaml
from underact_cli.errors import ConfigError

from .conftest import CONFIGS, assert_one_line_error, invoke, leaves_nothing, one_line

BASE = CONFIGS / "paper_vi_b_2link.yaml"


def mutated(tmp_path: Path, edit) -> Path:
    data = parse_yaml(BASE.read_text())
    edit(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def set_(path, value):
    def edit(data):
        node = data
        for key in path[:-1]:
            node = node.setdefault(key, {}) if isinstance(node, dict) else node[key]
        node[path[-1]] = value
    return edit


BAD_FILES = {
    "unknown top-level key": (set_(["colour"], "red"), "colour: unknown key"),
    "unknown nested key": (set_(["robot", "links", 0, "massss"], 1.0), "robot.links.0.massss: unknown key"),
    "negative mass": (set_(["robot", "links", 1, "mass"], -1.0), "robot.links.1.mass: Input should be greater than 0"),
    "m_S below 1": (set_(["timing", "m_S"], 0), "timing.m_S: Input should be greater than 0"),
    "start of wrong length": (set_(["motion", "start"], [0, 0, 0]), "motion.start: has 3 values, the robot has 2"),
    "goal of wrong length": (set_(["motion", "goal"], [90]), "motion.goal: has 1 values, the robot has 2"),
    "no active joint": (set_(["robot", "links", 0, "joint"], "passive"), "robot.links: no active joint"),
    "unknown joint type": (set_(["robot", "links", 0, "joint"], "motor"), "robot.links.0.joint: Input should be"),
    "unknown robot kind": (set_(["robot", "kind"], "delta_robot"), "robot: Input tag 'delta_robot'"),
    "wrong type": (set_(["timing", "m"], "six"), "timing.m: Input should be a valid integer"),
    "unknown input mode": (set_(["robot", "input"], "velocity"), "robot.input: Input should be"),
    "initial error length": (set_(["perturbations", "initial_error"], [1.0]),
                             "perturbations.initial_error: has 1 values"),
    "negative mu": (set_(["controllers", "el", "mu"], -1e-4), "controllers.el.mu: Input should be greater than 0"),
    "NaN goal": (set_(["motion", "goal"], [float("nan"), 0.0]), "motion.goal.0: Input should be a finite number"),
    "infinite initial error": (set_(["perturbations", "initial_error"], [0.0, float("inf")]),
                               "perturbations.initial_error.1: Input should be a finite number"),
    "infinite noise": (set_(["perturbations", "noise"], {"position": float("inf")}),
                       "perturbations.noise.position: Input should be a finite number"),
    "infinite link length": (set_(["robot", "links", 0, "length"], float("inf")),
                             "robot.links.0.length: Input should be a finite number"),
    "input limit per joint of the wrong length": (set_(["robot", "input_limit"], [1.0, 2.0]),
                                                  "robot.input_limit: has 2 values, the robot has 1 active joint"),
    "negative input limit in a list": (set_(["robot", "input_limit"], [-1.0]),
                                       "robot.input_limit.0: Input should be greater than 0"),
    "fewer input values than states": (set_(["timing", "m"], 3),
                                       "timing.m: 3 input values of 1 active joint cannot steer the 4 states"),
    "negative noise seed": (set_(["perturbations", "seed"], -1),
                            "perturbations.seed: Input should be greater than or equal to 0"),
    "plant mass made negative": (set_(["perturbations", "plant"], {"scale": {"mass": [1.0, -1.0]}}),
                                 "perturbations.plant.scale.mass: makes the plant's link 2 mass -1; it must be "
                                 "positive"),
    "plant friction made negative": (set_(["perturbations", "plant"], {"offset": {"dry": -1.0}}),
                                     "perturbations.plant.offset.dry: makes the plant's link 1 dry"),
    "centre of mass beyond the link": (set_(["robot", "links", 0, "com"], 0.5),
                                       "robot.links.0.com: 0.5 m lies beyond the link's length 0.4 m"),
    "boolean for a number": (set_(["robot", "links", 0, "mass"], True),
                             "robot.links.0.mass: expected a number, not the boolean true"),
    "assumed delay as long as the run": (set_(["controllers", "no"], {"assumed_delay": 100.0}),
                                         "controllers.no.assumed_delay: 100 s is not shorter than"),
    "negative assumed delay": (set_(["controllers", "el", "assumed_delay"], -0.01),
                               "controllers.el.assumed_delay: Input should be greater than or equal to 0"),
    "the delay a controller was told by the plant": (set_(["controllers", "no"], {"compensate_delay": True}),
                                                     "controllers.no.compensate_delay: unknown key; it is now "
                                                     "controllers.no.assumed_delay"),
    "zero planning time budget": (set_(["planning"], {"time_budget": 0}),
                                  "planning.time_budget: Input should be greater than 0"),
    "planning beyond the size bound": (set_(["timing", "m"], 10000),
                                       "timing.m: 10000 samples of 1 input, each 48 RK4 steps"),
    "sample time below a microsecond": (set_(["timing", "T"], 1e-9),
                                        "timing.T: Input should be greater than or equal to 0.000001"),
    "zero RK4 substeps": (set_(["timing", "substeps"], 0), "timing.substeps: Input should be greater than 0"),
    "a name that is a path": (set_(["name"], "../elsewhere"), "name: '../elsewhere' must be letters"),
    "an empty name": (set_(["name"], ""), "name: '' must be letters"),
    "a controller listed twice": (set_(["simulation", "controllers"], ["ff", "el", "ff"]),
                                  "simulation.controllers: ff given more than once"),
    "no controller": (set_(["simulation", "controllers"], []),
                      "simulation.controllers: List should have at least 1 item"),
    "an unknown controller": (set_(["simulation", "controllers"], ["ff", "pid"]), "simulation.controllers.1:"),
    "zero divergence bound": (set_(["simulation", "divergence_bound"], 0),
                              "simulation.divergence_bound: Input should be greater than 0"),
    "zero LM iterations": (set_(["controllers", "no", "iterations"], 0),
                           "controllers.no.iterations: Input should be greater than 0"),
    "a torque limit with torque input": (lambda d: (set_(["robot", "input"], "torque")(d),
                                                    set_(["robot", "torque_limit"], 2.0)(d)),
                                         "robot.torque_limit: only with input: acceleration"),
    "IPOPT planning with a torque limit": (lambda d: (set_(["robot", "torque_limit"], 2.0)(d),
                                                     set_(["planning", "solver"], "ipopt")(d)),
                                           "planning.solver: ipopt does not take robot.torque_limit"),
    "an unknown planning solver": (set_(["planning", "solver"], "snopt"), "planning.solver: Input should be"),
    "a description that is not text": (set_(["description"], [1, 2]), "description: Input should be a valid string"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_config_file(case, tmp_path):
    """End to end: ``underact plan`` exits with 2 and one line naming the file and the key, before any
    work and without writing anything."""
    edit, message = BAD_FILES[case]
    path = mutated(tmp_path, edit)
    with leaves_nothing(tmp_path):
        proc = invoke("plan", str(path), "-o", str(tmp_path / "out.h5"))
    assert one_line(proc).startswith(f"error: {path}: ")
    assert message in one_line(proc)


@pytest.mark.parametrize("case", ["negative mass", "unknown nested key", "start of wrong length"])
def test_bad_config_file_on_the_command_line(case, tmp_path):
    path = mutated(tmp_path, BAD_FILES[case][0])
    proc = invoke("plan", str(path), "-o", str(tmp_path / "out.h5"))
    assert_one_line_error(proc, str(path), BAD_FILES[case][1])
    assert not (tmp_path / "out.h5").exists()


def test_malformed_yaml(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\nrobot: {kind: planar_arm\n  links: [\n")
    proc = invoke("plan", str(path))
    assert_one_line_error(proc, str(path), "invalid YAML", "line")


def test_top_level_must_be_a_mapping(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_config(path)


def test_missing_file(tmp_path):
    proc = invoke("plan", str(tmp_path / "nope.yaml"))
    assert_one_line_error(proc, "nope.yaml", "no such file")


BAD_OVERRIDES = {
    "robot.links.5.mass=1": "override robot.links.5: no such item (robot.links has 2 items)",
    "robot.links.1.mass=-2": "robot.links.1.mass: Input should be greater than 0",
    "timing.m_S": "expected KEY=VALUE",
    "robot.links.1.mas=2": "robot.links.1.mas: unknown key",
    "motion.start.0.x=1": "motion.start.0 is a value, not a mapping",
}


@pytest.mark.parametrize("override", sorted(BAD_OVERRIDES))
def test_bad_override(override, tmp_path):
    with leaves_nothing(tmp_path):
        proc = invoke("plan", str(BASE), "--set", override, "-o", str(tmp_path / "o.h5"))
    assert_one_line_error(proc, str(BASE), BAD_OVERRIDES[override])


def test_override_reaches_nested_list_items():
    config = load_config(BASE, ["robot.links.1.mass=1.2", "controllers.el.mu=1e-4",
                                "perturbations.initial_error=[0, -10]"])
    assert config.robot.links[1].mass == 1.2
    assert config.controllers.el.mu == 1e-4
    assert config.perturbations.initial_error == [0, -10]


def test_override_creates_optional_blocks():
    data = {"a": {}}
    apply_override(data, "a.b.c=3", "x")
    assert data == {"a": {"b": {"c": 3}}}


def test_no_key_is_a_controller_name_not_a_boolean():
    config = ua.load_config(BASE)
    assert set(config.reference.final_errors) == {"ff", "el", "no"}


def test_units_are_converted_to_si():
    config = ua.load_config(BASE)
    assert config.q_goal == pytest.approx([1.5707963267948966, 0.7853981633974483])
    assert config.build_timing().T_S == pytest.approx(0.032)


def _accepts(schema: dict, defs: dict, value: object) -> bool:
    """Whether every key of ``value`` is one the JSON Schema allows (types are pydantic's to check)."""
    if "$ref" in schema:
        return _accepts(defs[schema["$ref"].split("/")[-1]], defs, value)
    branches = schema.get("anyOf") or schema.get("oneOf")
    if branches:
        return any(_accepts(b, defs, value) for b in branches)
    if isinstance(value, dict) and schema.get("type") == "object" and "properties" in schema:
        assert schema.get("additionalProperties") is False  # editors flag unknown keys, as underact does
        return all(k in schema["properties"] and _accepts(schema["properties"][k], defs, v) for k, v in value.items())
    if isinstance(value, dict):
        return schema.get("type") == "object" and all(_accepts(schema.get("additionalProperties", {}), defs, v)
                                                      for v in value.values())
    if isinstance(value, list) and "items" in schema:
        return all(_accepts(schema["items"], defs, v) for v in value)
    return not isinstance(value, dict)


@pytest.mark.parametrize("kind, pattern", [("config", "*.yaml"), ("sweep", "sweeps/*.yaml")])
def test_json_schema_takes_every_key_of_the_shipped_files_and_no_other(kind, pattern):
    import json

    from underact_cli.config.yaml_input import read_yaml

    proc = invoke("schema", kind)
    assert proc.returncode == 0, proc.stderr
    schema = json.loads(proc.stdout)
    files = sorted(CONFIGS.glob(pattern))
    assert files
    for path in files:
        data = read_yaml(path)
        assert _accepts(schema, schema.get("$defs", {}), data), path
        nested = next(v for v in data.values() if isinstance(v, dict))
        nested["misspelt_key"] = 1
        assert not _accepts(schema, schema.get("$defs", {}), data), path
        del nested["misspelt_key"]
        data["naem"] = "misspelt"
        assert not _accepts(schema, schema.get("$defs", {}), data), path


@pytest.mark.parametrize(("old", "new"), [("controllers.mu_EL", "controllers.el.mu"),
                                          ("controllers.iterations", "controllers.no.iterations"),
                                          ("controllers.no_start", "controllers.no.start")])
def test_a_key_of_the_older_layout_names_its_new_place(old, new, tmp_path):
    with pytest.raises(ConfigError) as exc:
        load_config(BASE, [f"{old}=1"])
    assert str(exc.value) == f"{BASE}: {old}: unknown key; it is now {new}"
    data = parse_yaml(BASE.read_text())
    data["controllers"][old.split(".")[1]] = 1
    path = tmp_path / "old.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=f"{old}: unknown key; it is now {new}"):
        load_config(path)


def test_a_sweep_over_a_moved_key_names_its_new_place(tmp_path):
    from underact_cli.sweep import load_sweep

    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump({"name": "s", "base": str(BASE), "controllers": ["el"],
                                    "axes": [{"key": "controllers.mu_EL", "values": [0.1]}]}))
    with pytest.raises(ConfigError, match="controllers.mu_EL: no such key; it is now controllers.el.mu"):
        load_sweep(path)


def test_a_key_given_twice_is_an_error_naming_the_key_and_line(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text(BASE.read_text() + "\nname: again\n")
    proc = invoke("plan", str(path), "-o", str(tmp_path / "o.h5"))
    assert_one_line_error(proc, str(path), "duplicate key 'name'", "line")


def test_text_with_brackets_is_printed_as_it_is(tmp_path):
    """User text goes to the terminal escaped: rich would read [b] as markup and drop it."""
    path = tmp_path / "[b]x.yaml"
    path.write_text(BASE.read_text())
    proc = invoke("plan", str(path), "--set", "timing.m=-1", "-o", str(tmp_path / "o.h5"))
    assert_one_line_error(proc, str(path), "timing.m")


def test_the_planning_section_is_the_planners_settings_each_default_once():
    """Every planner setting is a planning key with the planner's default (mu0 too, which a config once could
    not set), and a value set in the config reaches the planner."""
    import dataclasses

    from underact_cli.core.planning import PlanningSettings

    config = load_config(CONFIGS / "paper_vi_b_2link.yaml")
    assert config.planning.settings() == PlanningSettings()
    for f in dataclasses.fields(PlanningSettings):
        assert f.name in type(config.planning).model_fields and f.metadata["description"]
    changed = load_config(CONFIGS / "paper_vi_b_2link.yaml", ["planning.mu0=0.25", "planning.kkt_iterations=7"])
    assert changed.planning.settings() == dataclasses.replace(PlanningSettings(), mu0=0.25, kkt_iterations=7)
