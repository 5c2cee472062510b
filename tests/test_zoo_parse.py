"""The zoo's ``policy_kwargs`` / ``normalize`` strings are parsed by a whitelist, never evaluated (issue 11).

References: Python's own ``eval`` (what rl-zoo3 does, used here on the shipped, trusted files only) and
``ast.literal_eval`` for plain literals.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest
import torch
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl.zoo import allowed_classes, load_zoo_entry, model_kwargs, parse_zoo_value

ZOO = Path(__file__).resolve().parents[1] / "agents"
TASK = "lqr_gym/LinearPendulum-v0"


def _payloads(marker: Path) -> list[str]:
    m = str(marker)
    return [
        f"dict(net_arch=[th.os.system('touch {m}')])",
        f"dict(net_arch=[64], activation_fn=open('{m}', 'w'))",
        f"dict(x=__import__('os').system('touch {m}'))",
        f"dict(x=th.load('{m}'))",
        "dict(x=[c for c in ().__class__.__base__.__subclasses__()])",
        f"dict(x=(lambda: open('{m}', 'w'))())",
        "dict(x=nn.Module)",  # an allowed module, a name outside the whitelist
        "dict(**{'a': 1})",
        "dict(net_arch=[64] * 2)",
    ]


def test_payload_is_real(tmp_path: Path) -> None:
    """The first payload does run a command under the old evaluator (so the refusal test can fail)."""
    marker = tmp_path / "ran"
    eval(_payloads(marker)[0], {"__builtins__": {}}, {"dict": dict, "nn": torch.nn, "th": torch})
    assert marker.exists()


@pytest.mark.parametrize("index", range(9))
def test_malicious_strings_refused_without_running(tmp_path: Path, index: int) -> None:
    marker = tmp_path / "ran"
    text = _payloads(marker)[index]
    with pytest.raises(InvalidArgumentError) as info:
        parse_zoo_value("policy_kwargs", text)
    assert info.value.argument == "policy_kwargs"
    assert not marker.exists()


def test_refused_through_the_zoo_naming_the_key(tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    bad = f"dict(net_arch=[th.os.system('touch {marker}')])"
    entry = load_zoo_entry("ppo", TASK, overrides={"policy_kwargs": bad})
    with pytest.raises(InvalidArgumentError, match="policy_kwargs") as info:
        model_kwargs(entry, 1)
    assert info.value.argument == "policy_kwargs"
    with pytest.raises(InvalidArgumentError) as info:  # refused when read (an entry's KeepBest reads normalize)
        load_zoo_entry("ppo", TASK, overrides={"normalize": f"dict(norm_obs=open('{marker}', 'w'))"}
                       ).normalize_kwargs()
    assert info.value.argument == "normalize"
    assert not marker.exists()


def test_syntax_errors_and_limits() -> None:
    for text in ("dict(", "", "a b", "[" * 4000 + "]" * 4000, "[" * 10_001):
        with pytest.raises(InvalidArgumentError, match="policy_kwargs"):
            parse_zoo_value("policy_kwargs", text)


def test_accepted_forms() -> None:
    value = parse_zoo_value(
        "policy_kwargs",
        "dict(net_arch=dict(pi=[], vf=[64, 64]), log_std_init=-5.0, ortho_init=False, activation_fn=nn.Tanh, "
        "optimizer_class=th.optim.Adam, optimizer_kwargs={'eps': 1e-5}, sizes=(1, +2), name='x', none=None)",
    )
    assert value == {
        "net_arch": {"pi": [], "vf": [64, 64]}, "log_std_init": -5.0, "ortho_init": False,
        "activation_fn": torch.nn.Tanh, "optimizer_class": torch.optim.Adam, "optimizer_kwargs": {"eps": 1e-5},
        "sizes": (1, 2), "name": "x", "none": None,
    }
    for spelling in ("nn.ReLU", "th.nn.ReLU", "torch.nn.ReLU"):
        assert parse_zoo_value("k", spelling) is torch.nn.ReLU
    assert all(isinstance(c, type) for c in allowed_classes().values())


_literals = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=5),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=4), children, max_size=4)
    | st.tuples(children, children),
    max_leaves=12,
)


@settings(max_examples=200, deadline=None)
@given(_literals)
def test_literals_agree_with_literal_eval(value: object) -> None:
    text = repr(value)
    got = parse_zoo_value("k", text)
    want = ast.literal_eval(text)
    assert repr(got) == repr(want) or (isinstance(want, float) and math.isclose(got, want))  # type: ignore[arg-type]


def _shipped_strings() -> list[tuple[str, str, str, str]]:
    out = []
    for path in sorted(ZOO.glob("*.yml")):
        data = yaml.safe_load(path.read_text())
        for key, entry in data.items():
            for name in ("policy_kwargs", "normalize"):
                if isinstance(entry.get(name), str):
                    out.append((path.name, key, name, entry[name]))
    return out


def test_every_shipped_entry_parses_as_eval_reads_it() -> None:
    """Every string in agents/*.yml parses, to what rl-zoo3's eval makes of it (trusted files only)."""
    strings = _shipped_strings()
    assert len(strings) >= 5
    for file, key, name, text in strings:
        want = eval(text, {"__builtins__": {}}, {"dict": dict, "nn": torch.nn, "th": torch})
        assert parse_zoo_value(name, text) == want, (file, key, name)
