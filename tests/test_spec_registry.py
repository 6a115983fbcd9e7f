"""The spec grammar and the registry: names, parameters, world defaults, validation, plugins and good error
messages."""

from __future__ import annotations

import dataclasses

import pytest

from agents import registry
from agents.base import TaskPlayer
from agents.dqn.config import DQNConfig
from agents.parameters import OneOf, ParameterError, Range, field_docs
from agents.scripted.tracker import TrackerPlayer
from agents.spec import AgentSpec, SpecError, parse_spec, split_specs
from arena.cli.app import app
from arena.core.errors import UserError
from tests.helpers import runner


def test_specs_parse_parameters_and_checkpoints():
    spec = parse_spec("mprl(h_y=6, r_agree=0.3,r_disagree=-0.1, tag='a,b', greedy=true)@runs/q.npz")
    assert spec == AgentSpec(
        "mprl", {"h_y": 6, "r_agree": 0.3, "r_disagree": -0.1, "tag": "a,b", "greedy": True}, "runs/q.npz"
    )
    assert parse_spec(str(spec)) == spec
    assert parse_spec("dqn@model.pt") == AgentSpec("dqn", {}, "model.pt")
    assert split_specs("mprl(h_y=6,r_agree=0.3),mpc, ql") == ["mprl(h_y=6,r_agree=0.3)", "mpc", "ql"]


@pytest.mark.parametrize(
    "text, message",
    [
        ("tracker(x", "malformed agent spec"),
        ("tracker(x))", "unbalanced"),
        ("(x=1)", "malformed agent spec"),
        ("t(x)", "malformed parameter"),
        ("t(x=1,x=2)", "given twice"),
        ("t@", "malformed agent spec"),
        ("t(x=)", "empty parameter"),
    ],
)
def test_malformed_specs_say_what_is_wrong(text, message):
    with pytest.raises(SpecError, match=message):
        parse_spec(text)


def test_registry_builds_agents_with_typed_parameters():
    agent = registry.create("tracker(deadzone=3)")
    assert isinstance(agent, TrackerPlayer) and agent.deadzone == 3.0 and isinstance(agent.deadzone, float)
    assert {"random", "tracker", "cpu"} <= set(registry.names("pong"))
    with pytest.raises(SpecError, match="no parameter 'speed'"):
        registry.create("tracker(speed=2)")
    with pytest.raises(ParameterError, match="deadzone='wide' is not a float"):
        registry.create("tracker(deadzone=wide)")


def test_unknown_agents_get_close_suggestions():
    with pytest.raises(registry.UnknownAgentError, match="did you mean tracker"):
        registry.create("trakcer")


def test_entry_point_plugins_are_found(monkeypatch):
    class FakePoint:
        name = "mirror"

        def load(self):
            return TrackerPlayer

    monkeypatch.setattr(registry, "entry_points", lambda group: [FakePoint()] if group == "arena.agents" else [])
    assert "mirror" in registry.names("pong")
    assert isinstance(registry.create("mirror(deadzone=1.5)"), TrackerPlayer)


def test_entry_point_plugins_name_their_worlds(monkeypatch):
    class Balancer(TrackerPlayer):
        worlds = ("pendulum",)

    point = type("Point", (), {"name": "balancer", "load": lambda self: Balancer})()
    monkeypatch.setattr(registry, "entry_points", lambda group: [point])
    assert "balancer" in registry.names("pendulum") and "balancer" not in registry.names("pong")
    assert isinstance(registry.create("balancer", "pendulum"), Balancer)


@pytest.mark.parametrize("world", registry.WORLDS)
def test_builtin_lists_agree_with_the_classes_and_names_follow_the_rule(world):
    for entry in registry.entries(world):
        assert world in entry.cls.worlds, f"{entry.name} is listed for {world}"
        assert entry.cls.name == entry.name and entry.cls.__name__.endswith("Player")
        if issubclass(entry.cls, TaskPlayer):
            task = entry.cls.tasks[world]
            assert task.world == world and task.__name__.startswith(world.capitalize())
    classes = {registry.entry(name, other).cls for other in registry.WORLDS for name in registry.names(other)}
    for cls in classes:
        for other in cls.worlds:
            assert cls.name in registry.names(other), f"{cls.name} plays {other} but is not listed there"


def test_one_class_per_algorithm_with_one_task_per_world():
    for name in ("mprl", "ql", "mpc", "dqn"):
        pong, pendulum = registry.entry(name, "pong"), registry.entry(name, "pendulum")
        assert pong.cls is pendulum.cls and pong.task is not pendulum.task
    tasks = {name: {w: registry.entry(name, w).task.__name__ for w in registry.WORLDS} for name in ("mprl", "ql")}
    assert tasks == {
        "mprl": {"pong": "PongHandover", "pendulum": "PendulumHandover"},
        "ql": {"pong": "PongState", "pendulum": "PendulumState"},
    }


@pytest.mark.parametrize("world", registry.WORLDS)
def test_every_default_is_an_allowed_value_and_every_world_default_a_parameter(world):
    for entry in registry.entries(world):
        parameters = {p.name: p for p in entry.parameters}
        assert set(entry.world_defaults) <= set(parameters), entry.name
        for parameter in parameters.values():
            assert parameter.check(entry.name, parameter.default) == parameter.default
            if parameter.kind in (int, float) and parameter.name not in ("r_agree", "r_disagree"):
                assert any(isinstance(c, Range) for c in parameter.constraints), f"{entry.name}.{parameter.name}"


def test_world_defaults_differ_where_the_worlds_do():
    def defaults(name: str, world: str) -> dict:
        return {p.name: p.default for p in registry.entry(name, world).parameters}

    assert (defaults("mprl", "pong")["epsilon"], defaults("mprl", "pendulum")["epsilon"]) == (0.01, 0.0)
    assert (defaults("ql", "pong")["ties"], defaults("ql", "pendulum")["ties"]) == ("stay", "random")
    assert defaults("dqn", "pong")["pretrained"] and defaults("dqn", "pendulum")["pretrained"]
    assert registry.create("mprl").epsilon == 0.01 and registry.create("mprl", "pendulum").epsilon == 0.0
    assert registry.create("mprl(epsilon=0.2)", "pendulum").epsilon == 0.2


BAD_VALUES = [
    ("pong", "ql(alpha=2)", "ql parameter alpha=2.0 is out of range; it takes a float in [0, 1]"),
    ("pendulum", "ql(alpha=2)", "ql parameter alpha=2.0 is out of range; it takes a float in [0, 1]"),
    ("pong", "mprl(h_y=-1)", "mprl parameter h_y=-1.0 is out of range; it takes a float in [0, 80]"),
    ("pong", "mprl(gamma=inf)", "gamma=inf is not a finite number"),
    ("pendulum", "mprl(gamma=inf)", "gamma=inf is not a finite number"),
    ("pong", "ql(epsilon=nan)", "epsilon=nan is not a finite number"),
    ("pendulum", "mprl(epsilon=nan)", "epsilon=nan is not a finite number"),
    ("pong", "mprl(r_agree=-inf)", "r_agree=-inf is not a finite number; it takes a float in [-1, 1]"),
    ("pong", "mpc(effort=nan)", "mpc parameter effort=nan is not a finite number"),
    ("pendulum", "mpc(speed_weight=nan)", "speed_weight=nan is not a finite number"),
    ("pendulum", "mpc(speed_weight=0)", "speed_weight=0.0 is out of range; it takes a float in [1e-06, 1000000]"),
    ("pendulum", "mpc(angle_margin=45)", "angle_margin=45.0 is out of range; it takes a float in [0, 45)"),
    ("pong", "mpc(deadzone=1)", "deadzone=1.0 is out of range; it takes a float in [0, 1)"),
    ("pong", "dqn(lr=nan)", "dqn parameter lr=nan is not a finite number"),
    ("pendulum", "dqn(lr=0)", "lr=0.0 is out of range; it takes a float in (0, 1]"),
    ("pong", "dqn(gamma=2)", "dqn parameter gamma=2.0 is out of range"),
    ("pendulum", "dqn(gamma=2)", "dqn parameter gamma=2.0 is out of range"),
    ("pong", "dqn(batch_size=0)", "batch_size=0 is out of range; it takes an int in [1, 65536]"),
    ("pendulum", "dqn(buffer_size=100000000000)", "buffer_size=100000000000 is out of range"),
    ("pong", "mprl(horizon=100000000)", "horizon=100000000 is out of range; it takes an int in [1, 500]"),
    ("pong", "mpc(horizon=0)", "horizon=0 is out of range"),
    ("pendulum", "mpc(horizon=100000000)", "horizon=100000000 is out of range; it takes an int in [1, 500]"),
    ("pong", "mprl(horizon=2.5)", "horizon=2.5 is not an int"),
    ("pong", "mprl(ties=sometimes)", "ties='sometimes' is not a choice; it takes one of stay, random"),
    ("pendulum", "ql(ties=sometimes)", "ties='sometimes' is not a choice"),
    ("pendulum", "mprl(controller=pid)", "controller='pid' is not a choice; it takes one of rule, mpc"),
    ("pendulum", "mprl(lookahead=-1)", "lookahead=-1.0 is out of range"),
    ("pong", "dqn(mode=rgb)", "mode='rgb' is not a choice; it takes one of features, pixels"),
    ("pong", "dqn(pretrained=1)", "pretrained=1 is not a bool"),
    ("pong", "random(actions=4)", "actions=4 is out of range"),
    ("pong", "tracker(deadzone=-1)", "deadzone=-1.0 is out of range"),
]


@pytest.mark.parametrize(("world", "spec", "message"), BAD_VALUES)
def test_every_bad_value_is_one_parameter_error_in_every_world(world, spec, message):
    with pytest.raises(ParameterError) as caught:
        registry.create(spec, world)
    assert isinstance(caught.value, UserError) and isinstance(caught.value, ValueError)
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_a_spec_for_the_other_world_names_its_parameters():
    with pytest.raises(SpecError, match="no parameter 'h_y'"):
        registry.create("mprl(h_y=4)", "pendulum")
    with pytest.raises(SpecError, match="no parameter 'mode'"):
        registry.create("dqn(mode=pixels)", "pendulum")
    with pytest.raises(registry.UnknownAgentError, match=r"unknown pendulum agent 'tracker' \(it plays pong\)"):
        registry.create("tracker", "pendulum")


def test_constraints_read_as_words():
    assert str(Range(0, 1)) == "[0, 1]" and str(Range(0, 1, open_high=True)) == "[0, 1)"
    assert str(Range(0, None, open_low=True)) == "> 0" and str(Range(None, 0.5)) == "≤ 0.5"
    assert str(OneOf("stay", "random")) == "one of stay, random"
    assert Range(0, 1).admits(1) and not Range(0, 1, open_high=True).admits(1) and not Range(0, 1).admits(-0.1)


def test_dqn_parameters_are_the_config_fields_each_default_written_once():
    fields = {field.name: field for field in dataclasses.fields(DQNConfig)}
    docs = field_docs(DQNConfig)
    assert set(docs) == set(fields) and all(docs.values())
    assert docs["lr"] == "Adam learning rate"
    for world in registry.WORLDS:
        parameters = {p.name: p for p in registry.entry("dqn", world).parameters}
        assert set(fields) <= set(parameters)
        for name, field in fields.items():
            assert parameters[name].doc == docs[name]
            assert parameters[name].default == registry.entry("dqn", world).world_defaults.get(name, field.default)
    agent = registry.create("dqn(lr=0.001, eps_end=0.1, pretrained=false)")
    assert agent.settings == DQNConfig(lr=0.001, eps_end=0.1)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["play", "ql(alpha=2)", "vs", "cpu"], "ql parameter alpha=2.0 is out of range; it takes a float in [0, 1]"),
        (["play", "mprl(h_y=-1)", "vs", "tracker"], "mprl parameter h_y=-1.0 is out of range"),
        (["play", "tracker", "vs", "dqn(gamma=2)"], "dqn parameter gamma=2.0 is out of range"),
        (["pendulum", "--agents", "ql(alpha=2)"], "ql parameter alpha=2.0 is out of range; it takes a float in [0, 1]"),
        (["pendulum", "--agents", "mpc,mprl(epsilon=nan)"], "mprl parameter epsilon=nan is not a finite number"),
        (["pendulum", "--agents", "dqn(lr=nan)"], "dqn parameter lr=nan is not a finite number"),
    ],
)
def test_bad_values_on_the_command_line_are_one_line_and_exit_2(args, message):
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert message in " ".join(result.output.split()) and "Traceback" not in result.output


def test_name_at_fresh_is_the_untrained_player_even_where_a_checkpoint_ships():
    shipped, fresh = registry.create("dqn"), registry.create("dqn@fresh")
    shipped.reset(0)
    fresh.reset(0)
    assert shipped.pretrained and shipped._weights_from is not None
    assert not fresh.pretrained and fresh._weights_from is None
    assert len(registry.create("mprl@fresh").q) == 0
    assert str(parse_spec("mprl(h_y=6)@fresh")) == "mprl(h_y=6)@fresh"
