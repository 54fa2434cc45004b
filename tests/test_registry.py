"""The controller registry: the config schema, the factory, the figures and the tables all derive from it."""

from __future__ import annotations

import pytest

import underact_cli as ua
from underact_cli.analysis.figures import style
from underact_cli.config.controllers import CONTROLLER_NAMES, CONTROLLERS, paper_order
from underact_cli.runtime.experiment import make_controller

from .conftest import CONFIGS, paper_plan

VI_B = CONFIGS / "paper_vi_b_2link.yaml"


def test_every_registered_controller_is_selectable_built_and_drawn():
    """On the cart-pole, whose goal (at rest, the pole hanging) every controller can hold, LQR too."""
    config, plan = paper_plan("cart_pole_transfer.yaml")
    selected = ua.load_config(VI_B, [f"simulation.controllers=[{','.join(CONTROLLER_NAMES)}]"])
    assert selected.simulation.controllers == list(CONTROLLER_NAMES)
    styles = set()
    for name, entry in CONTROLLERS.items():
        controller = make_controller(name, config, plan)
        assert controller.name == name and isinstance(controller, ua.Controller)
        styles.add((entry.style.linestyle, entry.style.marker, entry.style.color))
        assert style(name) is entry.style
    assert len(styles) == len(CONTROLLERS)  # every controller is told apart in the figures


def test_the_config_has_a_section_for_each_controller_with_settings():
    config = ua.load_config(VI_B)
    for name, entry in CONTROLLERS.items():
        if entry.settings is None:
            assert not hasattr(config.controllers, name)
        else:
            assert isinstance(getattr(config.controllers, name), entry.settings)
    with pytest.raises(ua.ConfigError, match="controllers.el.mu: Field required"):
        ua.load_config(VI_B, ["controllers.el={}"])  # mu_EL has no default
    assert ua.load_config(VI_B, ["controllers.no={}"]).controllers.no == CONTROLLERS["no"].settings()


def test_an_unknown_controller_is_refused_with_the_known_ones():
    with pytest.raises(ua.ConfigError) as exc:
        ua.load_config(VI_B, ["simulation.controllers=[ff, pid]"])
    assert "simulation.controllers.1" in str(exc.value) and all(f"'{c}'" in str(exc.value) for c in CONTROLLER_NAMES)


def test_the_settings_reach_the_controller():
    config = ua.load_config(VI_B, ["controllers.no.mu=0.5", "controllers.no.iterations=3",
                                   "controllers.no.damping=fixed", "controllers.no.start=el"])
    no = make_controller("no", config, paper_plan("paper_vi_b_2link.yaml")[1])
    assert (no.mu, no.iterations, no.adaptive, no.guarded_start) == (0.5, 3, False, False)


def test_tables_follow_the_registry_order():
    assert paper_order(["no", "ff", "el_initial", "el"]) == ["ff", "el", "el_initial", "no"]
    assert paper_order(["no", "custom", "ff"]) == ["ff", "no", "custom"]


def test_an_online_controllers_table_columns_are_summary_statistics_a_sweep_file_keeps():
    """What the point tables show of an online controller is in every sweep file (and nothing else is asked)."""
    from dataclasses import fields

    from underact_cli.core.simulation import SolverSummary
    from underact_cli.storage import SWEEP_SOLVER_STATISTICS

    summary = {f.name for f in fields(SolverSummary)}
    for entry in CONTROLLERS.values():
        assert bool(entry.columns) == entry.online, entry.name
        assert set(entry.columns) <= set(SWEEP_SOLVER_STATISTICS) <= summary, entry.name
