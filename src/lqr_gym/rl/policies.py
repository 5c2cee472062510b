"""Bias-free actors for SB3's TD3, SAC, PPO and A2C: a policy with ``π(0) = 0`` by construction.

On a regulation task whose observation is the state (no observed time, reference or offset), the optimum is
linear in the observation, ``u*_t = K_t x_t`` (notes (2.2.11)), so it vanishes at the origin
and is positively homogeneous. SB3's MLP actors carry a bias in every layer, which leaves the learned action
at rest, ``π(0)``, free: ``scripts/gap_anatomy.py`` found TD3's closed loops resting at false equilibria of
the gap table's tasks, where a nonzero torque at rest balances gravity. Without biases, any activation with
``σ(0) = 0`` gives ``π(0) = 0`` exactly; with ReLU (TD3's and SAC's default) the network is also positively
homogeneous, ``f(αo) = α f(o)`` for ``α ≥ 0``, so every linear policy is in the class and the policy
extrapolates linearly to large states (TD3 and SAC squash ``f`` with ``tanh``, which keeps the origin and is
linear to 0.3% below |u| = 0.1, the scale of these tasks' actions in RL units). This is the prior ARS gets
from a linear policy, kept for networks.

Use it only where ``π*(0) = 0``: the tests check every zoo entry naming it against the task's optimum. It is
wrong on AffinePendulum-v0 (the optimum has a feedforward), on tracking tasks and on tasks that observe the
time (``K_t x`` is not homogeneous in ``(x, t)``), and it needs raw observations (``normalize`` would move
the origin).

* :class:`BiasFreeTD3Policy` — TD3's actor ``tanh(W_L σ(… σ(W_1 o)))``; its critics keep their biases (``Q*``
  has a constant term under process noise).
* :class:`BiasFreeSACPolicy` — SAC's mean ``W_L σ(… σ(W_1 o))`` (``tanh``-squashed); the log-std head keeps its
  bias, so the exploration noise at rest is learned as before.
* :class:`BiasFreeActorCriticPolicy` — PPO's and A2C's Gaussian mean ``W_L σ(… σ(W_1 o))`` (their default
  activation is ``tanh``: ``π(0) = 0``, not homogeneous); the value path keeps its biases.

A task that observes the time (``observe_time=True``: the last observation is ``τ = t/T``) has the optimum
``u*_t = K_t x_t``, linear in the state at every step but not homogeneous in ``(x, τ)``. For it:

* :class:`GainScheduledTD3Policy` — TD3's actor ``tanh(G(τ) x)``, a gain matrix ``G(τ)`` (``m × n``) made by an
  MLP of the time alone: ``π(0, τ) = 0`` for every ``τ`` and every time-varying linear policy ``K(τ) x`` is in
  the class (up to the MLP's approximation of ``K``). Registered as ``"GainScheduledMlpPolicy"`` of TD3.

An affine task (AffinePendulum-v0: ``u* = K_t x + k_t``, (2.3.7)) needs a free action at rest:

* :class:`OffsetTD3Policy` — TD3's actor ``tanh(f(o) + b)``: the bias-free network plus one learned output
  offset ``b`` (0 at the start), so every affine policy ``K x + k`` is in the class. Registered as
  ``"OffsetMlpPolicy"`` of TD3.

A task whose equilibrium is not observed as 0 (the nonlinear pendulum and cart-pole observe ``(cos θ, sin θ)``,
so upright at rest is ``o* = (1, 0, 0)`` on PendulumBalance-v0) takes ``policy_kwargs:
dict(rest_observation=[...])`` on every bias-free policy: the actor (PPO's and A2C's policy path) is the bias-free
network of ``o − o*`` (:class:`Shift`), so ``π(o*) = 0`` exactly. Use it where the task's optimum vanishes at
``o*``: the tests check every entry that names it (the state observed as ``o*`` is an equilibrium under zero
action whose stage cost is 0, and every cost is non-negative, so ``π*(o*) = 0`` at every step).

A Gaussian actor whose MLP saturates away from rest (``scripts/gap_anatomy.py``: PPO's first action at its worst
starts is 0.2-0.5 of the optimal one while its gain at rest is 1.0-1.6x the optimum's) gets a linear path beside
the network:

* :class:`LinearSkipActorCriticPolicy` — PPO's and A2C's Gaussian mean ``W_h f(o) + c W_o o + b``: SB3's MLP
  ``f`` (biases, tanh) plus a linear map of the observation itself (``c``: ``policy_kwargs: skip_scale``), so
  every affine policy ``K o + k`` is in the class with ``f``'s head at 0 and the policy extrapolates linearly
  where ``f`` flattens. It is SB3's action head over
  the latent ``(f(o), c·o)`` (:class:`LinearSkip`), initialised as SB3 initialises the head (orthogonal, gain 0.01).
  Registered as ``"LinearSkipMlpPolicy"`` of PPO and A2C; it fits every task (nothing is assumed at rest).

They are registered as the policy alias ``"BiasFreeMlpPolicy"`` of TD3, SAC, PPO and A2C when this module is
imported (the zoo imports it; rl-zoo3: ``--gym-packages lqr_gym lqr_gym.rl.policies``), so a zoo entry names
it as ``policy: 'BiasFreeMlpPolicy'``. SB3 saves and loads the models as usual, and
:func:`lqr_gym.rl.sb3_io.load_sb3_model` rebuilds them (it accepts the classes ``policy_aliases`` lists).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, TypeVar, cast

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import A2C, PPO, SAC, TD3
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor, create_mlp
from stable_baselines3.sac.policies import Actor as SACActor
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import Actor as TD3Actor
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

from lqr_gym.errors import InvalidArgumentError

__all__ = [
    "ALIAS",
    "GAIN_SCHEDULED_ALIAS",
    "LINEAR_SKIP_ALIAS",
    "OFFSET_ALIAS",
    "BiasFreeActorCriticPolicy",
    "BiasFreeSACPolicy",
    "BiasFreeTD3Policy",
    "GainScheduledTD3Policy",
    "LinearSkip",
    "LinearSkipActorCriticPolicy",
    "OffsetTD3Policy",
    "Shift",
    "register",
]

#: The policy name a zoo entry (or ``TD3("BiasFreeMlpPolicy", env)``) uses.
ALIAS = "BiasFreeMlpPolicy"
#: The policy name of the gain-scheduled TD3 actor (tasks with ``observe_time=True``).
GAIN_SCHEDULED_ALIAS = "GainScheduledMlpPolicy"
#: The policy name of the TD3 actor with a bias-free network and one output offset (affine tasks).
OFFSET_ALIAS = "OffsetMlpPolicy"
#: The policy name of the PPO/A2C actor with a linear path beside its MLP.
LINEAR_SKIP_ALIAS = "LinearSkipMlpPolicy"

M = TypeVar("M", bound=nn.Module)


def _require_flatten(actor: nn.Module, kind: str, why: str) -> None:
    """Refuse a features extractor other than SB3's ``FlattenExtractor`` (``actor``: the actor or its extractor)."""
    extractor = actor if isinstance(actor, BaseFeaturesExtractor) else getattr(actor, "features_extractor", None)
    if extractor is not None and not isinstance(extractor, FlattenExtractor):
        raise InvalidArgumentError("features_extractor_class", f"a {kind} actor needs SB3's FlattenExtractor "
                                   f"({why}), got {type(extractor).__name__}")


def _check_origin_preserved(actor: nn.Module, activation_fn: type[nn.Module], use_sde: bool = False) -> None:
    """Refuse the settings under which the actor would not map 0 to 0 (``actor``: the actor or its extractor)."""
    _require_flatten(actor, "bias-free", "a learned extractor may move the origin")
    if float(activation_fn()(torch.zeros(1)).abs().item()) != 0.0:
        raise InvalidArgumentError("activation_fn", f"a bias-free actor needs an activation with f(0) = 0, "
                                   f"{activation_fn.__name__} has f(0) != 0")
    if use_sde:
        raise InvalidArgumentError("use_sde", "state-dependent exploration is not supported by the bias-free "
                                   "SAC actor")


def _without_biases(module: M) -> M:
    """``module`` with every ``nn.Linear`` (itself, or inside an ``nn.Sequential``) replaced by a freshly
    initialised bias-free one of the same shape; other layers (activations, ``tanh``) are kept."""
    if isinstance(module, nn.Linear):
        return cast(M, nn.Linear(module.in_features, module.out_features, bias=False))
    if isinstance(module, nn.Sequential):
        return cast(M, nn.Sequential(*(_without_biases(m) for m in module)))
    return module


class Shift(nn.Module):
    """``o ↦ o − o*``: the observation relative to a fixed rest observation ``o*`` (a buffer, saved with the
    model), so that a bias-free network after it maps ``o*`` to 0."""

    rest: torch.Tensor

    def __init__(self, rest: Sequence[float]) -> None:
        super().__init__()
        self.register_buffer("rest", torch.as_tensor(np.asarray(rest, dtype=np.float32)))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return obs - self.rest


def _rest_observation(value: Sequence[float] | None, observation_space: spaces.Space[Any]) -> tuple[float, ...] | None:
    """``value`` checked against ``observation_space``: a finite vector of its (flat) size, or ``None``."""
    if value is None:
        return None
    if not isinstance(observation_space, spaces.Box):
        raise InvalidArgumentError("rest_observation", f"needs a Box observation space, got "
                                   f"{type(observation_space).__name__}")
    try:
        rest = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError("rest_observation", f"expected a vector of numbers, got {value!r}") from exc
    size = int(np.prod(observation_space.shape))
    if rest.ndim != 1 or rest.size != size:
        raise InvalidArgumentError("rest_observation", f"expected {size} number(s) (the flat observation), got "
                                   f"shape {rest.shape}")
    if not np.all(np.isfinite(rest)):
        raise InvalidArgumentError("rest_observation", f"must be finite, got {value!r}")
    return tuple(float(v) for v in rest)


def _shifted(mlp: nn.Sequential, rest: tuple[float, ...] | None) -> nn.Sequential:
    """``mlp`` reading ``o − rest`` (:class:`Shift` as its first layer), or ``mlp`` itself without a rest
    observation."""
    return mlp if rest is None else nn.Sequential(Shift(rest), *mlp)


class BiasFreeTD3Actor(TD3Actor):
    """SB3's TD3 actor with every linear layer bias-free: ``μ(o) = tanh(W_L σ(… σ(W_1 o)))``, ``μ(0) = 0``."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        _check_origin_preserved(self, self.activation_fn)
        self.mu = _without_biases(self.mu)


def _with_output_bias(mlp: nn.Sequential) -> nn.Sequential:
    """``mlp`` (bias-free) with a bias on its last ``nn.Linear`` only, initialised to 0 (the start is bias-free)."""
    layers = list(mlp)
    last = max(i for i, m in enumerate(layers) if isinstance(m, nn.Linear))
    linear = cast(nn.Linear, layers[last])
    head = nn.Linear(linear.in_features, linear.out_features, bias=True)
    with torch.no_grad():
        head.weight.copy_(linear.weight)
        nn.init.zeros_(head.bias)
    layers[last] = head
    return nn.Sequential(*layers)


class OffsetTD3Actor(TD3Actor):
    """SB3's TD3 actor ``μ(o) = tanh(f(o) + b)``: a bias-free network ``f`` (positively homogeneous with ReLU)
    plus one learned output offset ``b``, the class of an affine optimum ``u = K x + k`` (notes (2.3.7))."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        _check_origin_preserved(self, self.activation_fn)
        self.mu = _with_output_bias(_without_biases(self.mu))


class BiasFreeSACActor(SACActor):
    """SB3's SAC actor with a bias-free mean path: ``mean(o) = W_L σ(… σ(W_1 o))``; the log-std head keeps its bias."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        _check_origin_preserved(self, self.activation_fn, self.use_sde)
        self.latent_pi = _without_biases(self.latent_pi)
        self.mu = _without_biases(self.mu)
        # log_std (from SACActor) reads the bias-free latent features and keeps its own bias.


class GainSchedule(nn.Module):
    """``o = (x, τ) ↦ tanh(G(τ) x)``: the last coordinate schedules an ``m × n`` gain made by an MLP of ``τ``.

    Parameters
    ----------
    obs_dim
        ``n + 1``: the state and the observed time ``τ = t/T`` last.
    action_dim
        ``m``.
    net_arch, activation_fn
        The hidden layers of the MLP ``τ ↦ vec G(τ)`` (SB3's ``create_mlp``); any activation keeps ``π(0, τ) = 0``,
        which holds because the action is linear in ``x``.
    """

    def __init__(self, obs_dim: int, action_dim: int, net_arch: list[int], activation_fn: type[nn.Module]) -> None:
        super().__init__()
        if obs_dim < 2:
            raise InvalidArgumentError("observation_space", f"a gain-scheduled actor needs the state and the time "
                                       f"(t/T, last) in the observation, got {obs_dim} coordinate(s)")
        self.state_dim, self.action_dim = obs_dim - 1, action_dim
        self.gain = nn.Sequential(*create_mlp(1, self.state_dim * action_dim, net_arch, activation_fn))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x, tau = obs[..., :-1], obs[..., -1:]
        gain = self.gain(tau).view(*obs.shape[:-1], self.action_dim, self.state_dim)
        return torch.tanh((gain @ x.unsqueeze(-1)).squeeze(-1))


class GainScheduledTD3Actor(TD3Actor):
    """SB3's TD3 actor with ``μ(x, τ) = tanh(G(τ) x)`` (:class:`GainSchedule`), ``μ(0, τ) = 0`` at every time."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        _require_flatten(self, "gain-scheduled", "the time must stay the last coordinate")
        self.mu = nn.Sequential(GainSchedule(self.features_dim, get_action_dim(self.action_space), self.net_arch,
                                             self.activation_fn))


A = TypeVar("A", bound=nn.Module)


def _make_actor(policy: TD3Policy | SACPolicy, actor_class: type[A],
                features_extractor: BaseFeaturesExtractor | None) -> A:
    """SB3's ``make_actor`` with another actor class. Each policy below still defines its own ``make_actor``:
    :mod:`lqr_gym.rl.sb3_io` identifies a saved policy class by a method it defines."""
    actor_kwargs = policy._update_features_extractor(policy.actor_kwargs, features_extractor)
    return actor_class(**actor_kwargs).to(policy.device)


class GainScheduledTD3Policy(TD3Policy):
    """SB3's ``TD3Policy`` whose actor (and target actor) is :class:`GainScheduledTD3Actor`."""

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> GainScheduledTD3Actor:
        return _make_actor(self, GainScheduledTD3Actor, features_extractor)


class OffsetTD3Policy(TD3Policy):
    """SB3's ``TD3Policy`` whose actor (and target actor) is :class:`OffsetTD3Actor`."""

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> OffsetTD3Actor:
        return _make_actor(self, OffsetTD3Actor, features_extractor)


class BiasFreeTD3Policy(TD3Policy):
    """SB3's ``TD3Policy`` whose actor (and target actor) is :class:`BiasFreeTD3Actor`.

    ``rest_observation`` (``o*``, optional): the actor reads ``o − o*`` (:class:`Shift`), so ``π(o*) = 0``;
    the critics read ``o`` as SB3's do. The other arguments are ``TD3Policy``'s.
    """

    def __init__(self, observation_space: spaces.Space[Any], action_space: spaces.Box, lr_schedule: Any,
                 *args: Any, rest_observation: Sequence[float] | None = None, **kwargs: Any) -> None:
        self.rest_observation = _rest_observation(rest_observation, observation_space)  # make_actor reads it
        super().__init__(observation_space, action_space, lr_schedule, *args, **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "rest_observation": self.rest_observation}

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> BiasFreeTD3Actor:
        actor = _make_actor(self, BiasFreeTD3Actor, features_extractor)
        actor.mu = _shifted(actor.mu, self.rest_observation)
        return actor


class BiasFreeSACPolicy(SACPolicy):
    """SB3's ``SACPolicy`` whose actor is :class:`BiasFreeSACActor`.

    ``rest_observation`` (``o*``, optional): the actor's mean and log-std read ``o − o*`` (:class:`Shift`), so
    the mean is 0 at ``o*``; the critics read ``o``. The other arguments are ``SACPolicy``'s.
    """

    def __init__(self, observation_space: spaces.Space[Any], action_space: spaces.Box, lr_schedule: Any,
                 *args: Any, rest_observation: Sequence[float] | None = None, **kwargs: Any) -> None:
        self.rest_observation = _rest_observation(rest_observation, observation_space)  # make_actor reads it
        super().__init__(observation_space, action_space, lr_schedule, *args, **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "rest_observation": self.rest_observation}

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> BiasFreeSACActor:
        actor = _make_actor(self, BiasFreeSACActor, features_extractor)
        actor.latent_pi = _shifted(actor.latent_pi, self.rest_observation)
        return actor


class _BiasFreeDiagGaussian(DiagGaussianDistribution):
    """SB3's diagonal Gaussian whose mean head is a bias-free linear layer (the log-std stays a free vector)."""

    def proba_distribution_net(self, latent_dim: int, log_std_init: float = 0.0) -> tuple[nn.Module, nn.Parameter]:
        mean_actions = nn.Linear(latent_dim, self.action_dim, bias=False)
        log_std = nn.Parameter(torch.ones(self.action_dim) * log_std_init, requires_grad=True)
        return mean_actions, log_std


class BiasFreeActorCriticPolicy(ActorCriticPolicy):
    """SB3's ``ActorCriticPolicy`` (PPO, A2C) with a bias-free policy path: ``mean(o) = W_L σ(… σ(W_1 o))``.

    The value path keeps its biases; the action noise is SB3's state-independent log-std.
    ``rest_observation`` (``o*``, optional): the policy path reads ``o − o*`` (:class:`Shift`), so the mean is
    0 at ``o*``; the value path reads ``o``. The other arguments are ``ActorCriticPolicy``'s.
    """

    def __init__(self, observation_space: spaces.Space[Any], action_space: spaces.Space[Any], lr_schedule: Any,
                 *args: Any, rest_observation: Sequence[float] | None = None, **kwargs: Any) -> None:
        self.rest_observation = _rest_observation(rest_observation, observation_space)  # the builder reads it
        super().__init__(observation_space, action_space, lr_schedule, *args, **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "rest_observation": self.rest_observation}

    def _build_mlp_extractor(self) -> None:
        super()._build_mlp_extractor()
        _check_origin_preserved(self.pi_features_extractor, self.activation_fn)
        policy_net = _without_biases(self.mlp_extractor.policy_net)
        self.mlp_extractor.policy_net = _shifted(policy_net, self.rest_observation).to(self.device)

    def _build(self, lr_schedule: Any) -> None:
        if type(self.action_dist) is not DiagGaussianDistribution:
            raise InvalidArgumentError("use_sde", f"the bias-free actor-critic supports SB3's diagonal Gaussian "
                                       f"actions only, not {type(self.action_dist).__name__}")
        self.action_dist = _BiasFreeDiagGaussian(self.action_dist.action_dim)
        super()._build(lr_schedule)


class LinearSkip(nn.Module):
    """``o ↦ (f(o), c·o)``: the latent of the network ``f`` with the observation itself appended (times a fixed
    scale ``c``, a buffer), so that a linear head over it is ``W_h f(o) + c W_o o + b``.

    Under Adam every weight moves at about the learning rate whatever its gradient's size, so ``c`` sets how fast
    the linear path moves the action against the network's ``W_h`` (one weight per latent, each latent O(1)).
    """

    scale: torch.Tensor

    def __init__(self, mlp: nn.Module, scale: float = 1.0) -> None:
        super().__init__()
        self.mlp = mlp
        self.register_buffer("scale", torch.tensor(float(scale)))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.mlp(obs), self.scale * obs], dim=-1)


def _skip_scale(value: Any) -> float:
    """``value`` checked as a linear path's scale: a finite number > 0."""
    try:
        scale = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError("skip_scale", f"expected a number, got {value!r}") from exc
    if not np.isfinite(scale) or scale <= 0.0:
        raise InvalidArgumentError("skip_scale", f"must be finite and > 0, got {value!r}")
    return scale


class LinearSkipActorCriticPolicy(ActorCriticPolicy):
    """SB3's ``ActorCriticPolicy`` (PPO, A2C) whose Gaussian mean is ``W_h f(o) + c W_o o + b``: the action head
    reads the MLP's latent and the observation (:class:`LinearSkip`).

    ``skip_scale`` (``c``, default 1): the linear path's input scale (:class:`LinearSkip`). The value path, the
    log-std and the other arguments are ``ActorCriticPolicy``'s.
    """

    def __init__(self, observation_space: spaces.Space[Any], action_space: spaces.Space[Any], lr_schedule: Any,
                 *args: Any, skip_scale: float = 1.0, **kwargs: Any) -> None:
        self.skip_scale = _skip_scale(skip_scale)  # the builder reads it
        super().__init__(observation_space, action_space, lr_schedule, *args, **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "skip_scale": self.skip_scale}

    def _build_mlp_extractor(self) -> None:
        super()._build_mlp_extractor()
        _require_flatten(self.pi_features_extractor, "linear-skip", "the skip path reads the flat observation")
        skip = LinearSkip(self.mlp_extractor.policy_net, self.skip_scale)
        # SB3 types policy_net as nn.Sequential but only calls it (MlpExtractor.forward_actor).
        self.mlp_extractor.policy_net = cast(nn.Sequential, skip.to(self.device))
        self.mlp_extractor.latent_dim_pi += int(self.pi_features_extractor.features_dim)


def register() -> None:
    """Add ``"BiasFreeMlpPolicy"`` to the ``policy_aliases`` of TD3, SAC, PPO and A2C and
    ``"GainScheduledMlpPolicy"`` and ``"OffsetMlpPolicy"`` to TD3's and ``"LinearSkipMlpPolicy"`` to PPO's and
    A2C's (idempotent)."""
    TD3.policy_aliases.setdefault(ALIAS, BiasFreeTD3Policy)
    TD3.policy_aliases.setdefault(GAIN_SCHEDULED_ALIAS, GainScheduledTD3Policy)
    TD3.policy_aliases.setdefault(OFFSET_ALIAS, OffsetTD3Policy)
    SAC.policy_aliases.setdefault(ALIAS, BiasFreeSACPolicy)
    PPO.policy_aliases.setdefault(ALIAS, BiasFreeActorCriticPolicy)
    A2C.policy_aliases.setdefault(ALIAS, BiasFreeActorCriticPolicy)
    PPO.policy_aliases.setdefault(LINEAR_SKIP_ALIAS, LinearSkipActorCriticPolicy)
    A2C.policy_aliases.setdefault(LINEAR_SKIP_ALIAS, LinearSkipActorCriticPolicy)


register()
