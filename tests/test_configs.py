"""Every config group option and every experiment preset composes (Hydra compose API), and the paper aliases
reach the groups."""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_dir
from hydra.types import RunMode

from pomrl.config import CONF_DIR as CONF  # the package's configs; the import registers their resolvers

EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))
VARIANTS = sorted(p.stem for p in (CONF / "variant").glob("*.yaml"))


def _compose(overrides, name="config"):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(name, overrides=overrides, return_hydra_config=True)


def test_the_paper_figures_have_presets():
    assert {"fig3a", "fig3b", "fig3c", "fig4"} <= set(EXPERIMENTS)


@pytest.mark.parametrize("exp", EXPERIMENTS)
def test_experiment_presets_compose_with_every_cell(exp):
    cfg = _compose([f"+experiment={exp}"])
    params = cfg.hydra.sweeper.params
    assert cfg.hydra.mode == RunMode.MULTIRUN and params.seed == "0,1,2"
    assert cfg.hydra.sweep.subdir.startswith("cell=") and cfg.hydra.sweep.subdir.endswith("/seed=0")
    for v in params["variant"].split(","):
        assert v in VARIANTS
        c = _compose([f"+experiment={exp}", f"variant={v}", "seed=2"])
        assert c.seed == 2 and c.time_limit_s > 0 and c.k <= c.workers
        assert c.opp.name == {"fig3a": "static", "options": "static"}.get(exp, "simple")
        assert c.algo.name == ("a3c" if v == "a3c" else "pi_a3c")  # the families' A3C is pi_a3c with k = 0
        assert (c.k == 0) == (v == "a3c" or (v.endswith("_a3c") and "_pi_" not in v))


def test_variants_set_what_their_names_say():
    assert _compose(["variant=pi_a3c_r150"]).rollouts == 150
    assert _compose(["variant=pi_a3c_k6"]).k == 6
    assert _compose(["variant=pi_a3c_nn"]).demo.rollout_policy == "network"


@pytest.mark.parametrize("opp", sorted(p.stem for p in (CONF / "opp").glob("*.yaml")))
def test_opponent_alias(opp):
    assert _compose([f"opp={opp}"]).opp.name == opp


def test_top_level_aliases_reach_the_groups():
    cfg = _compose(["k=3", "rollouts=150", "seed=7", "workers=4"])
    assert cfg.k == 3 and cfg.demo.rollouts == 150 and cfg.seed == 7


@pytest.mark.parametrize("name", ["evaluate", "play"])
def test_other_entry_points_compose(name):
    cfg = _compose(["rollouts=150"], name=name)
    assert cfg.demo.rollouts == 150


def test_every_config_key_has_a_comment():
    """Every pomrl key carries a one-line comment (Hydra's own `hydra:` block and list items are exempt)."""
    missing = []
    for p in CONF.rglob("*.yaml"):
        in_hydra = False
        for n, line in enumerate(p.read_text().splitlines(), 1):
            s = line.strip()
            if line.startswith("hydra:"):
                in_hydra = True
            elif line and not line[0].isspace() and not line.startswith("#"):
                in_hydra = False
            if in_hydra or not s or s.startswith("#") or s.startswith("- ") or s.endswith(":"):
                continue
            if "#" not in line:
                missing.append(f"{p.relative_to(CONF)}:{n}: {s}")
    assert not missing, "\n".join(missing)


def test_the_families_differ_only_where_their_files_say():
    """paper_*: the paper's hyperparameters and the k / 24 demonstrator share; fast_*: the recipe."""
    from omegaconf import OmegaConf

    paper = OmegaConf.to_container(_compose(["variant=paper_pi_a3c_r75"]), resolve=True)
    assert paper["algo"]["lr"] == 1e-4 and paper["algo"]["gamma"] == 0.999 and paper["algo"]["demo_share"] == 1 / 24
    assert paper["model"]["action_filter"] == "none" and paper["demo"]["opponent_model"] == "random"
    assert OmegaConf.to_container(_compose(["variant=paper_pi_a3c_k6"]), resolve=True)["algo"]["demo_share"] == 0.25
    fast = OmegaConf.to_container(_compose(["variant=fast_pi_r150", "opp=simple"]), resolve=True)
    assert fast["rollouts"] == 150 and fast["model"]["action_filter"] == "safe"
    assert fast["demo"]["opponent_model"] == "simple"  # the recipe's demonstrator models the real opponent


HINGE_PI = ("hinge_pi_r75", "hinge_pi_r150")


def test_the_hinge_family_acts_unfiltered_and_learns_the_filter_as_a_label():
    """hinge_*: the recipe with no filter when acting, the hinge on the filter's unsafe actions, DAgger labels."""
    from omegaconf import OmegaConf

    pi = OmegaConf.to_container(_compose(["variant=hinge_pi_r75", "opp=static"]), resolve=True)
    assert pi["k"] == 1 and pi["model"]["action_filter"] == "none" and pi["model"]["danger_planes"] == 10
    assert pi["algo"]["safety_coeff"] == 1.0 and pi["algo"]["safety_margin"] == 10.0 and pi["algo"]["lr"] == 5e-4
    assert pi["demo"]["acting"] == "learner" and pi["demo"]["action_filter"] == "safe"
    assert pi["demo"]["opponent_model"] == "static"  # the recipe's demonstrator models the real opponent
    a3c = OmegaConf.to_container(_compose(["variant=hinge_a3c", "opp=static"]), resolve=True)
    assert a3c["k"] == 0 and a3c["model"]["action_filter"] == "none" and a3c["algo"]["safety_coeff"] == 1.0
    control = OmegaConf.to_container(_compose(["variant=hinge_pi_safe_random", "opp=static"]), resolve=True)
    assert control["demo"].pop("planner") == "safe_random" and pi["demo"].pop("planner") == "uct"
    control.pop("hydra"), pi.pop("hydra")  # the variant's name in hydra's runtime choices
    assert control == pi  # the control differs from hinge_pi_r75 only in its labeller
    safe = OmegaConf.to_container(_compose(["variant=hinge_pi_safe_rollouts", "opp=static"]), resolve=True)
    assert safe["demo"].pop("rollout_policy") == "safe_random" and pi["demo"].pop("rollout_policy") == "random"
    assert safe["demo"].pop("tie_break") == "random" and pi["demo"].pop("tie_break") == "first"
    safe["demo"].pop("planner"), safe.pop("hydra")
    assert safe == pi  # safe rollouts differ from hinge_pi_r75 in the searcher's rollout moves and the tie-break only
    budgets = [OmegaConf.to_container(_compose([f"variant={v}", "opp=static"]), resolve=True) for v in HINGE_PI]
    for c, n in zip(budgets, (75, 150)):
        assert c.pop("rollouts") == n and c["demo"].pop("rollouts") == n
        c.pop("hydra")
    assert budgets[0] == budgets[1]  # hinge_pi_r150 differs from hinge_pi_r75 only in its budget


def test_presets_pick_their_opponent_and_budget_but_the_command_line_wins():
    c = _compose(["variant=fast_static"])
    assert c.opp.name == "static" and 0 < c.time_limit_s <= 900 and c.k == 0
    c = _compose(["variant=fast_static", "opp=simple", "k=3"])
    assert c.opp.name == "simple" and c.k == 3 and c.workers == 4
    assert _compose(["variant=fast_simple"]).opp.name == "simple"


def test_make_trains_front_door_is_the_one_run_student_on_15_minutes_and_takes_the_paper_aliases():
    import re

    from omegaconf import OmegaConf

    from pomrl.a3c.config import validate_train_config

    makefile = (CONF.parents[2] / "Makefile").read_text()
    assert re.search(r"^variant \?= fast_student_15min$", makefile, re.M)  # `make train` with no arguments
    door = OmegaConf.to_container(_compose(["variant=fast_student_15min"]), resolve=True)
    student = OmegaConf.to_container(_compose(["variant=fast_student"]), resolve=True)
    assert door.pop("time_limit_s") == 900 and student.pop("time_limit_s") == 3600
    door.pop("hydra"), student.pop("hydra")
    assert door == student  # the front door is fast_student on make train's 15 minutes
    assert door["opp"]["name"] == "static" and door["k"] == 0 and door["algo"]["entropy_coeff"] == 0.001
    assert door["eval_head"] == "student" and door["model"]["action_filter"] == "safe"  # the student acts unfiltered
    c = _compose(["variant=fast_student_15min", "opp=static", "k=3"])  # the brief's `make train opp=static k=3`
    assert c.k == 3 and c.workers == 4 and c.time_limit_s == 900
    validate_train_config(OmegaConf.to_container(c, resolve=True))


OPTION_VARIANTS = {  # issue 12's options on PI-A3C: each differs from fast_pi_r75 only in its own keys
    "fast_pi_visits": {"algo.imitation_target": "visits"},  # at the default temperature 1: the raw visits
    "fast_pi_values": {"algo.imitation_target": "values", "algo.imitation_temperature": 0.1},
    "fast_pi_danger": {"demo.trigger": "danger"},
    "fast_pi_adaptive": {"demo.budget": "adaptive"},
    "fast_pi_replay": {"algo.demo_replay": 20000},
    "fast_pi_learned_opp": {"demo.opponent_model": "learned"},
}


@pytest.mark.parametrize("variant", sorted(OPTION_VARIANTS))
def test_option_variants_differ_from_pi_a3c_only_in_their_option(variant):
    from omegaconf import OmegaConf

    from pomrl.a3c.config import config_differences

    def resolved(v):
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            cfg = compose("config", overrides=[f"variant={v}", "opp=simple"])  # without Hydra's own node
        return OmegaConf.to_container(cfg, resolve=True)

    base, option = resolved("fast_pi_r75"), resolved(variant)
    keys = config_differences(base, option, ignore=frozenset())  # every key, budgets and reporting included
    assert {k: OmegaConf.select(OmegaConf.create(option), k) for k in keys} == OPTION_VARIANTS[variant]
    assert variant in _compose(["+experiment=options"]).hydra.sweeper.params.variant.split(",")
