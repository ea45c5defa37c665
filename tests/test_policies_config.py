"""The trainer's config in sections, the train flags built from its fields, and the policy file's
action check: each piece alone, without a training run."""

import dataclasses

import pytest

from policies import cli
from policies.config import (CurriculumConfig, LoopConfig, OutputConfig, ReplayConfig, TrainConfig, load_config,
                             validate_config)
from policies.ddpg import AgentConfig
from policies.policy_file import check_action_digest


@pytest.mark.parametrize("section, field, value, expected", [
    (LoopConfig, "epochs", 0, "an integer >= 1"),
    (LoopConfig, "early_stop_success", 1.5, "a probability in [0, 1] or null"),
    (ReplayConfig, "replay_priority", "pareto", "one of uniform, energy"),
    (ReplayConfig, "demos", "", "the path of a demonstration file or null"),
    (CurriculumConfig, "curriculum_factor", 0.5, "a finite number >= 1"),
    (OutputConfig, "progress", "yes", "true or false"),
    (AgentConfig, "gamma", 1.0, "a number with 0 < gamma < 1"),
    (AgentConfig, "hidden", [64, 0], "a non-empty list of layer widths >= 1"),
])
def test_each_section_checks_its_own_fields(section, field, value, expected):
    assert section().problems() == []
    problems = section(**{field: value}).problems()
    assert problems == [(field, f"field {field!r} expected {expected}, got {value!r}")]


def test_every_bad_field_is_named_at_once_with_where_it_came_from():
    cfg = TrainConfig.from_dict({"epochs": 0, "gamma": 2.0, "curriculum_floor": -1.0, "threads": -1})
    with pytest.raises(ValueError) as e:
        validate_config(cfg, {"gamma": "a.yaml"})
    msg = str(e.value)
    for field in ("epochs", "curriculum_floor", "threads"):
        assert f"config: field {field!r} expected" in msg
    assert "a.yaml: field 'gamma' expected" in msg


def test_the_flat_mapping_names_each_field_once_and_reads_back():
    default = TrainConfig()
    sections = [f.name for f in dataclasses.fields(default) if dataclasses.is_dataclass(getattr(default, f.name))]
    assert sections == ["loop", "replay", "agent", "curriculum", "outputs"]
    names = [f.name for s in sections for f in dataclasses.fields(getattr(default, s))]
    assert len(names) == len(set(names))  # a flat key finds its section
    flat = TrainConfig().to_dict()
    assert set(names) <= set(flat) and not set(sections) & set(flat)
    cfg = TrainConfig.from_dict({**flat, "batch_size": 64, "lr_actor": 3e-4, "curriculum_floor": 0.1})
    assert (cfg.loop.batch_size, cfg.agent.lr_actor, cfg.curriculum.curriculum_floor) == (64, 3e-4, 0.1)
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg


def test_train_flags_set_config_fields_with_the_fields_types(tmp_path):
    fields = set(TrainConfig().to_dict())
    assert all(name in fields for _, name, _ in cli._field_flags())
    p = cli.train_parser()
    args = p.parse_args(["--epochs", "3", "--batches", "7", "--env-kwargs", '{"a": 1}', "--set", "progress=true",
                         "--no-progress", "--out", str(tmp_path / "r")])
    cfg, out, resume, init_from = cli.train_config(args)
    assert (cfg.loop.epochs, cfg.loop.n_batches, cfg.env_kwargs) == (3, 7, {"a": 1})
    assert cfg.outputs.progress is False and cfg.outputs.tensorboard is True  # --no-progress: the last word
    assert (out, resume, init_from) == (tmp_path / "r", None, None)
    with pytest.raises(SystemExit):
        p.parse_args(["--epochs", "2.5"])  # an int field takes an int flag
    with pytest.raises(ValueError, match="--env-kwargs: expected a JSON object"):
        cli.train_config(p.parse_args(["--env-kwargs", "[1]"]))


def test_a_yaml_value_of_the_wrong_type_names_the_file_and_field(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("demo_batch: many\n")
    with pytest.raises(ValueError, match=r"c\.yaml: field 'demo_batch' expected an integer, got 'many'"):
        load_config(bad)


def test_a_policy_acts_only_where_its_action_means_the_same():
    check_action_digest("abc", "abc", "env X")
    check_action_digest(None, "abc", "env X")  # unknown: passes
    check_action_digest("abc", None, "env X")
    with pytest.raises(ValueError, match=r"env X: .*action_digest def123456789 against abc"):
        check_action_digest("abc", "def1234567890", "env X")


def test_the_trainer_still_offers_the_names_that_moved():
    import policies.config
    import policies.reports
    import policies.rollout
    import policies.train

    for name, home in (("TrainConfig", policies.config), ("load_config", policies.config),
                       ("validate_config", policies.config), ("make_env", policies.rollout),
                       ("inspect_env", policies.rollout), ("EnvSpec", policies.rollout),
                       ("METRIC_FIELDS", policies.reports)):
        assert getattr(policies.train, name) is getattr(home, name)
