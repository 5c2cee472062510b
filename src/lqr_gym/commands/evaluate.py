"""``lqr-gym evaluate ENV --agent ...``: Monte Carlo cost of an agent with a 95% CI, beside ``J*``, and the gap.

Agents are named by a short spec resolved by :func:`resolve_agent`: ``lqr`` (finite-horizon optimum),
``lqr-inf`` (stationary DARE policy), ``ilqr`` / ``ddp`` (iLQR/DDP plans; the LQR law on LQ tasks),
``tracking`` / ``replay`` (tracking tasks) or a saved agent file: ``PATH.npz`` (see
:meth:`lqr_gym.agents.BaseAgent.save`) or ``PATH.zip``, an SB3 model from ``lqr-gym train``, plain SB3 or
rl-zoo3, read without unpickling (:mod:`lqr_gym.rl.sb3_io`; ``--algo``, ``--vecnormalize``, and the unsafe
``--trust-pickle``). Named agents come from :mod:`lqr_gym.agents.registry`, the table ``compare`` uses too
(``lqr-inf`` = ``lqr_stationary``, ``tracking`` = ``tracking_lqr``): to add a kind, add an entry there, or a
file loader to :data:`FILE_LOADERS`. Scores are always on the task as registered (plus ``--env-kwargs``):
never on the ``env_kwargs`` a zoo entry trains with.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lqr_gym.agents.registry import NAMED_AGENTS as AGENT_REGISTRY
from lqr_gym.agents.registry import agent_names_help
from lqr_gym.commands import (
    CLIError,
    add_env_arguments,
    console,
    fmt,
    fmt_pct,
    make_env,
    parse_env_kwargs,
)
from lqr_gym.errors import LQRGymError
from lqr_gym.problems import LQProblem

__all__ = ["FILE_LOADERS", "NAMED_AGENTS", "LoadOptions", "ResolvedAgent", "add_parser", "resolve_agent", "run"]


@dataclass
class ResolvedAgent:
    """An agent ready for :func:`lqr_gym.evaluation.evaluate`.

    Attributes
    ----------
    agent
        Any ``PolicyPredictor``.
    label
        Short name for tables (``lqr``, ``lqr-inf``, a file name).
    description
        One line saying what the agent is.
    analytic_cost
        The agent's own analytic expected cost on this task, if it has one (``None`` otherwise).
    """

    agent: Any
    label: str
    description: str
    analytic_cost: float | None = None


def _named_builder(name: str, spelling: str) -> Callable[[Any], ResolvedAgent]:
    """The builder of the registry agent ``name`` (:mod:`lqr_gym.agents.registry`), labelled ``spelling``."""

    def build(env: Any) -> ResolvedAgent:
        named = AGENT_REGISTRY[name]
        agent = named.build(env)
        if named.cost_takes_problem:
            problem = getattr(env.unwrapped, "problem", None)
            analytic = agent.expected_cost(problem) if isinstance(problem, LQProblem) else None
        else:
            analytic = agent.expected_cost()
        description = named.description.replace("{T}", str(getattr(agent, "horizon", "?")))
        return ResolvedAgent(agent, spelling, description, analytic)

    return build


@dataclass(frozen=True)
class LoadOptions:
    """How ``--agent PATH`` files are read (only SB3 zips use these).

    Attributes
    ----------
    algo
        ``--algo``: the algorithm of an SB3 zip that does not record it.
    vecnormalize
        ``--vecnormalize PATH``: the ``VecNormalize.save`` statistics the model was trained with
        (``"none"``: do not look for rl-zoo3's ``vecnormalize.pkl`` beside the zip).
    trust_pickle
        ``--trust-pickle``: unpickle the files with SB3's loaders (runs any code in them).
    env_id
        The task, for the zoo entry's ``policy_kwargs`` when a zip stores them only pickled.
    """

    algo: str | None = None
    vecnormalize: str | None = None
    trust_pickle: bool = False
    env_id: str | None = None


def _load_npz(path: Path, env: Any, options: LoadOptions) -> ResolvedAgent:
    from lqr_gym.agents.base import BaseAgent, LinearFeedbackAgent

    agent = BaseAgent.load(path)
    analytic = None
    problem = getattr(env.unwrapped, "problem", None)
    if isinstance(agent, LinearFeedbackAgent) and isinstance(problem, LQProblem):
        try:
            analytic = agent.expected_cost(problem)
        except LQRGymError:
            analytic = None
    return ResolvedAgent(agent, path.name, f"{type(agent).__name__} loaded from {path}", analytic)


def _zoo_policy_kwargs(env_id: str | None) -> Callable[[str], dict[str, Any] | None]:
    """``algo -> policy_kwargs`` of the zoo entry for ``env_id`` (parsed by the whitelist), or ``None``."""

    def lookup(algo: str) -> dict[str, Any] | None:
        from lqr_gym.rl.zoo import load_zoo_entry, parse_zoo_value

        if env_id is None:
            return None
        try:
            value = load_zoo_entry(algo, env_id).hyperparams.get("policy_kwargs")
        except LQRGymError:
            return None
        parsed = parse_zoo_value("policy_kwargs", value) if isinstance(value, str) else value
        return dict(parsed) if isinstance(parsed, dict) else None

    return lookup


def _load_sb3_zip(path: Path, env: Any, options: LoadOptions) -> ResolvedAgent:
    """An SB3 model zip (``lqr-gym train``, plain SB3, rl-zoo3) as a ``PolicyPredictor``, never unpickled."""
    from lqr_gym.rl.training import load_policy

    vecnormalize = None if options.vecnormalize in (None, "none") else options.vecnormalize
    try:
        policy = load_policy(
            path, algo=options.algo, env=env, vecnormalize=vecnormalize,
            find_vecnormalize=options.vecnormalize != "none",
            fallback_policy_kwargs=_zoo_policy_kwargs(options.env_id), trust_pickle=options.trust_pickle,
        )
    except LQRGymError as exc:
        raise CLIError(str(exc)) from None
    model = policy.model
    algo = str(getattr(model, "algo", None) or type(model).__name__).upper()
    norm = (f", observation statistics from {policy.normalization_source}"
            if policy.normalization_source is not None else ", no observation normalisation")
    trusted = " (unpickled: --trust-pickle)" if options.trust_pickle else ""
    return ResolvedAgent(policy, path.name, f"{algo} model loaded from {path}{norm}{trusted}", None)


NAMED_AGENTS: dict[str, Callable[[Any], ResolvedAgent]] = {
    spelling: _named_builder(a.name, spelling) for a in AGENT_REGISTRY.values() for spelling in (*a.aliases, a.name)
}
"""Agent name (every spelling of :data:`lqr_gym.agents.registry.NAMED_AGENTS`) → builder ``(env) -> ResolvedAgent``."""
FILE_LOADERS: dict[str, Callable[[Path, Any, LoadOptions], ResolvedAgent]] = {
    ".npz": _load_npz, ".zip": _load_sb3_zip,
}
"""File suffix → loader ``(path, env, options) -> ResolvedAgent``."""


def resolve_agent(spec: str, env: Any, options: LoadOptions | None = None) -> ResolvedAgent:
    """Turn ``--agent SPEC`` into an agent for ``env``: a name from :data:`NAMED_AGENTS` or an existing file.

    A file is read by the loader of its suffix (:data:`FILE_LOADERS`); there is no suffix guessing, so
    ``--agent X`` never silently opens ``X.zip``.

    Raises
    ------
    CLIError
        Unknown name, missing file, unsupported suffix, or a file its loader refuses.
    """
    opts = options if options is not None else LoadOptions()
    if spec in NAMED_AGENTS:
        try:
            return NAMED_AGENTS[spec](env)
        except LQRGymError as exc:
            if getattr(exc, "argument", None) != "env":
                raise
            # The builder says why this env does not suit it (no model/cost, no reference, a tracking
            # task for plain LQR, ...): report exactly that, without the "env: " prefix.
            env_id = env.spec.id if getattr(env, "spec", None) is not None else "this env"
            why = str(exc)
            why = "the env " + why.removeprefix("env: ") if why.startswith("env: ") else why
            raise CLIError(f"--agent {spec} cannot be built for {env_id}: {why}") from None
    path = Path(spec)
    kinds = ", ".join(NAMED_AGENTS) + ", or an existing agent file (" + ", ".join(
        f"PATH{s}" for s in FILE_LOADERS) + ")"
    if not path.is_file():
        hint = ""
        for suffix in FILE_LOADERS:
            if not path.suffix and path.with_name(path.name + suffix).is_file():
                hint = f"; did you mean {str(path.with_name(path.name + suffix))!r}?"
        what = "agent file not found" if path.suffix else "unknown agent"
        raise CLIError(f"{what}: {spec!r} is neither a named agent nor an existing file{hint} (expected {kinds})")
    loader = FILE_LOADERS.get(path.suffix)
    if loader is None:
        raise CLIError(f"unknown agent file type {path.suffix or '(no suffix)'!r} for {spec!r}: expected {kinds}")
    return loader(path, env, opts)


def run(args: argparse.Namespace) -> int:
    """Evaluate and print."""
    env_kwargs = parse_env_kwargs(args.env_kwargs)
    if args.episodes < 2:
        raise CLIError(f"--episodes must be at least 2 for a confidence interval, got {args.episodes}")
    if args.n_envs < 1:
        raise CLIError(f"--n-envs must be at least 1, got {args.n_envs}")
    if args.seed < 0:
        raise CLIError(f"--seed must be >= 0, got {args.seed}")
    if args.evaluator == "batched" and (args.n_envs != 1 or args.subproc):
        raise CLIError("--n-envs and --subproc are options of --evaluator sb3 (the batched evaluator runs "
                       "every episode in one vector env)")
    env_id, env = make_env(args.env, env_kwargs)
    try:
        resolved = resolve_agent(args.agent, env, LoadOptions(
            algo=args.algo, vecnormalize=args.vecnormalize, trust_pickle=args.trust_pickle, env_id=env_id))
        problem = getattr(env.unwrapped, "problem", None)
        j_star = None
        horizon = None
        if isinstance(problem, LQProblem):
            from lqr_gym.agents.lqr import LQRAgent

            optimal = getattr(env.unwrapped, "optimal_cost", None)
            j_star = float(optimal) if optimal is not None else LQRAgent.from_env(env).expected_cost()
            horizon = problem.horizon
    finally:
        env.close()

    from lqr_gym.evaluation import evaluate

    progress = args.progress if args.progress is not None else (sys.stderr.isatty() and not args.json)
    if args.evaluator == "sb3":
        from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

        result = evaluate(
            resolved.agent, env_id, env_kwargs=env_kwargs, n_episodes=args.episodes, seed=args.seed,
            evaluator="sb3", n_envs=args.n_envs, vec_env_cls=SubprocVecEnv if args.subproc else DummyVecEnv,
            progress=progress,
        )
    else:
        result = evaluate(resolved.agent, env_id, env_kwargs=env_kwargs, n_episodes=args.episodes,
                          seed=args.seed, progress=progress)
    gap = result.gap(j_star) if j_star not in (None, 0.0) else None
    exact = result.excess_gap(j_star) if gap is not None and j_star is not None else None
    if args.json:
        payload: dict[str, Any] = {
            "env_id": env_id,
            "env_kwargs": env_kwargs,
            "agent": resolved.label,
            "agent_description": resolved.description,
            "horizon": horizon,
            **result.to_dict(include_costs=args.costs),
            "j_star": j_star,
            "exact_gap": None if exact is None else exact.to_dict(),
            "gap": None if gap is None else gap.to_dict(),
            "agent_expected_cost": resolved.analytic_cost,
            "j_star_in_ci": None if j_star is None else result.contains(j_star),
        }
        print(json.dumps(payload, indent=2, default=str))
        return 0

    from rich import box
    from rich.table import Table

    T = f" · T={horizon}" if horizon is not None else ""
    pct = round(100 * result.confidence)
    table = Table(box=box.SIMPLE, show_header=False, pad_edge=False)
    # Labels and values never shrink (huge costs once squeezed the labels away); the notes column wraps.
    table.add_column(style="bold", no_wrap=True, min_width=len("gap (J − J*)/J*"))
    table.add_column(justify="right", no_wrap=True)
    table.add_column(overflow="fold")
    if exact is not None:
        table.add_row("gap (exact)", fmt_pct(exact.value),
                      f"{pct}% CI [{fmt_pct(exact.ci_low)}, {fmt_pct(exact.ci_high)}]")
    else:
        table.add_row("gap (exact)", "—", "no excess_cost on this task")
    table.add_row("mean cost J", fmt(result.mean_cost),
                  f"{pct}% CI [{fmt(result.ci_low)}, {fmt(result.ci_high)}]   (std {fmt(result.std, 4)})")
    if j_star is not None:
        table.add_row("optimum J*", fmt(j_star), "analytic (finite-horizon LQR)")
    else:
        table.add_row("optimum J*", "–", "no exact optimum for this task")
    if gap is not None:
        gap_ci = f"{pct}% CI [{fmt_pct(gap.ci_low)}, {fmt_pct(gap.ci_high)}]"
        table.add_row("MC gap (J − J*)/J*", fmt_pct(gap.value), gap_ci)
    out = console()
    out.print(f"[bold]{env_id}[/bold] · agent [bold]{resolved.label}[/bold] · {result.n_episodes} episodes "
              f"· seed {args.seed}{T}")
    out.print(table)
    out.print(f"agent: {resolved.description}", style="dim")
    if resolved.analytic_cost is not None:
        inside = result.contains(resolved.analytic_cost)
        verdict = "inside" if inside else "[red]OUTSIDE[/red]"
        out.print(f"analytic cost of this agent: {fmt(resolved.analytic_cost)} — {verdict} the {pct}% CI")
    how = "SB3 evaluate_policy" if args.evaluator == "sb3" else "batched evaluator (one native vector env)"
    out.print(f"J: {how}, cost = −return; episode i seeded {args.seed}+i for every agent; Student-t CIs. "
              "Exact gap: Σ_t info['excess_cost'] = Σ_t A*_t(x_t, u_t), unbiased for J − J*", style="dim")
    return 0


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``evaluate``."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "evaluate", help="Monte Carlo cost of an agent beside the optimum J*",
        description="Evaluate an agent on seeded episodes (episode i seeded SEED+i): the exact gap (mean episode "
        "excess cost / J*, from the env's info['excess_cost']) with its 95% CI as the headline, the mean episode "
        "cost with a 95% Student-t CI, the analytic optimum J* and the Monte Carlo gap (J − J*)/J*.",
    )
    add_env_arguments(parser)
    parser.add_argument("--agent", default="lqr", metavar="AGENT",
                        help=f"a named agent: {agent_names_help()} (default lqr); or PATH.npz (a saved "
                             "lqr_gym agent) or PATH.zip (an SB3 model from lqr-gym train, plain SB3 "
                             "model.save() or rl-zoo3; read without unpickling)")
    parser.add_argument("--algo", default=None, metavar="ALGO",
                        help="algorithm of an SB3 zip that does not record it (ppo, a2c, sac, td3, ars)")
    parser.add_argument("--vecnormalize", default=None, metavar="PATH",
                        help="VecNormalize statistics the SB3 model was trained with (default: the zip's own, "
                             "else rl-zoo3's <run>/<env>/vecnormalize.pkl beside the zip; 'none' for neither); "
                             "read by a whitelisting unpickler that runs none of the file's code")
    parser.add_argument("--trust-pickle", action="store_true",
                        help="UNSAFE: unpickle SB3 zips and vecnormalize.pkl with SB3's own loaders, which runs "
                             "any code a crafted file contains; only for files you trust")
    parser.add_argument("--episodes", "-n", type=int, default=100, help="number of episodes N (default 100)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of episode 0; episode i is seeded SEED+i (default 0)")
    parser.add_argument("--evaluator", choices=("batched", "sb3"), default="batched",
                        help="batched: every episode in one native vector env, one predict per step (default); "
                             "sb3: stable-baselines3's evaluate_policy, the reference path (same per-episode costs)")
    parser.add_argument("--n-envs", type=int, default=1, help="with --evaluator sb3: parallel sub-envs (default 1)")
    parser.add_argument("--subproc", action="store_true", help="with --evaluator sb3: use SubprocVecEnv")
    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                        help="progress bar on stderr (default: when stderr is a terminal)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--costs", action="store_true", help="with --json: include per-episode costs")
    parser.set_defaults(handler=run)
    return parser
