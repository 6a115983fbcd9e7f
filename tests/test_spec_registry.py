"""The spec grammar and the registry: names, parameters, checkpoints, plugins and good error messages."""

from __future__ import annotations

import pytest

from agents import registry
from agents.spec import AgentSpec, SpecError, parse_spec, split_specs
from agents.tracker import TrackerAgent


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
    assert isinstance(agent, TrackerAgent) and agent.deadzone == 3.0 and isinstance(agent.deadzone, float)
    assert {"random", "tracker", "cpu"} <= set(registry.names("pong"))
    with pytest.raises(SpecError, match="no parameter 'speed'"):
        registry.create("tracker(speed=2)")
    with pytest.raises(SpecError, match="takes a float"):
        registry.create("tracker(deadzone=wide)")


def test_unknown_agents_get_close_suggestions():
    with pytest.raises(registry.UnknownAgentError, match="did you mean tracker"):
        registry.create("trakcer")


def test_entry_point_plugins_are_found(monkeypatch):
    class FakePoint:
        name = "mirror"

        def load(self):
            return TrackerAgent

    monkeypatch.setattr(registry, "entry_points", lambda group: [FakePoint()] if group == "arena.agents" else [])
    assert "mirror" in registry.names("pong")
    assert isinstance(registry.create("mirror(deadzone=1.5)"), TrackerAgent)
