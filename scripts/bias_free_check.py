"""Summarise the paired checks of TD3 and SAC with SB3's MlpPolicy and with a structured actor.

Reads ``results/tune/check_td3_biasfree.jsonl`` (TD3, fresh seeds 103–105), ``check_sac_biasfree.jsonl`` (SAC,
tuning seeds 100–102), ``check_sac_biasfree_2.jsonl`` (SAC on BrokenMotor and Smooth, the same seeds) and
``check_sac_biasfree_3.jsonl`` (SAC on Laplacian and Stochastic, the same seeds), the checks of
``BiasFreeMlpPolicy``; ``check_td3_gainsched.jsonl`` (TD3 on TimeVaryingPendulum-v0 with ``observe_time=True``,
``GainScheduledMlpPolicy``) and ``check_td3_affine_offset.jsonl`` with
``check_td3_affine_default_fresh_seeds.jsonl`` (TD3 on AffinePendulum-v0, ``OffsetMlpPolicy``), fresh seeds 103–105;
``check_sac_balance_rest.jsonl`` (SAC on PendulumBalance-v0 with the rest-shifted bias-free actor, tuning seeds
100–102; paired by the cost over iLQR's, since that task has no exact optimum) and
``check_td3_balance_fresh_seeds.jsonl`` (TD3 there, the study's best trial against the default, fresh seeds), and
the same two on CartPoleBalance-v0 (``check_sac_cartpole_rest.jsonl``, ``check_td3_cartpole_fresh_seeds.jsonl``):
``scripts/check_recipe.py`` runs of each task's zoo entry with its ``policy`` set to SB3's or the structured one.
Session 16's checks on PendulumBalance-v0, seeds 100–105: ``check_{sac,td3}_balance_linlr.jsonl`` (the entry's
constant rate against the same rate decayed linearly to 0) and ``check_{ppo,a2c}_balance_rest.jsonl`` (the
default with MlpPolicy and with the rest-shifted bias-free actor), and ``check_ppo_balance_zoo_pendulum.jsonl``
(rl-zoo3's Pendulum-v1 recipe against the default's MlpPolicy arm), and ``check_{sac,td3,ppo}_balance_keepbest.jsonl``
(each entry with KeepBest against the same entry's runs above). Session 17's ``check_sac_swingup_keepbest.jsonl``
(SAC on PendulumSwingUp-v0, seeds 100–105; one run per seed gives both arms: the last iterate, scored before the
kept checkpoint is put back, and the kept checkpoint). Session 19's ``check_sac_laplacian_budget_8e4.jsonl`` with
``check_sac_laplacian_2e4_fresh_seeds.jsonl`` (SAC on Laplacian-v0 at 8·10⁴ steps against the entry's 2·10⁴), and
``check_td3_laplacian_budget_8e4.jsonl`` with ``check_td3_laplacian_4e4_fresh_seeds.jsonl`` (TD3 there, 8·10⁴
against 4·10⁴). Session 20's ``check_sac_smooth_entry_fresh_seeds.jsonl`` with
``check_sac_smooth_best_fresh_seeds.jsonl`` (SAC on SmoothPendulum-v0, the entry against its first study's best
trial, fresh seeds 103–105; the rule is by the mean gap). Session 21's ``check_td3_affine_budget_8e4.jsonl`` with
``check_td3_affine_2e4_fresh_seeds.jsonl`` (TD3 on AffinePendulum-v0 at 8·10⁴ steps against the entry's 2·10⁴),
and the same on SmoothPendulum-v0 (``check_td3_smooth_budget_8e4.jsonl`` with
``check_td3_smooth_2e4_fresh_seeds.jsonl``). Session 22's ``check_td3_{smooth,affine}_decay_8e4.jsonl`` (TD3 at 8·10⁴
steps with its rate decaying linearly to 0, against each task's entry) and ``check_sac_smooth_budget_8e4.jsonl`` with
``check_sac_smooth_2e4_tuning_seeds.jsonl`` and session 20's ``check_sac_smooth_best_fresh_seeds.jsonl`` (SAC on
SmoothPendulum-v0 at 8·10⁴ steps against the entry's 2·10⁴). Session 23's ``check_td3_smooth_halfrate_8e4.jsonl``
(TD3 on SmoothPendulum-v0 at 8·10⁴ steps with the constant rate 1.234·10⁻³, against the entry's decaying rate)
and ``check_td3_laplacian_budget_2e5.jsonl`` (TD3 on Laplacian-v0 at 2·10⁵ steps against the entry's 8·10⁴).
Session 24's ``check_sac_smooth_decay_8e4.jsonl`` (SAC on SmoothPendulum-v0 with its rate decaying linearly to 0,
against the entry's constant rate in ``check_sac_smooth_budget_8e4.jsonl``).
Writes ``results/{bias_free_td3,bias_free_sac,bias_free_sac_2,bias_free_sac_3,gain_scheduled_td3,offset_td3,
rest_shifted_sac,rest_shifted_td3,rest_shifted_sac_cartpole,rest_shifted_td3_cartpole,decaying_rate_sac_balance,
decaying_rate_td3_balance,rest_shifted_ppo,rest_shifted_a2c,pendulum_recipe_ppo_balance,keep_best_{sac,td3,ppo}_balance,keep_best_sac_swingup,
budget_sac_laplacian,budget_td3_laplacian,study_sac_smooth,budget_td3_affine,
budget_td3_smooth,decay_td3_smooth,decay_td3_affine,budget_sac_smooth,rate_td3_smooth,
budget_td3_laplacian_2e5,decay_sac_smooth}
.{md,json}``: per task
the exact gap (or cost over iLQR's) of each seed with either arm and the mean of log(value with / value without)
over all pairs, the adoption rule written before the runs (``results/tune/README.md``, Sessions 13–17). The first
SAC check's MlpPolicy arm also takes the 2·10⁴-step checkpoint of session 12's 4·10⁴-step runs
(``check_sac_budget_4e4.jsonl``) where it did not run that arm.

Usage::

    .venv/bin/python scripts/bias_free_check.py [--checks td3 sac sac2 sac3 td3-gain td3-offset sac-balance
    td3-balance sac-cartpole td3-cartpole sac-balance-lr td3-balance-lr ppo-balance a2c-balance
    ppo-balance-recipe sac-balance-keepbest td3-balance-keepbest ppo-balance-keepbest sac-swingup-keepbest
    sac-laplacian-budget td3-laplacian-budget sac-smooth-study td3-affine-budget
    td3-smooth-budget td3-smooth-decay td3-affine-decay sac-smooth-budget td3-smooth-rate
    td3-laplacian-2e5-budget sac-smooth-decay]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from keep_best_check import read_pairs as read_both_arms
from paired_check import Line, Pairs, final_gap, markdown, read_pairs, summarise, write

ROOT = Path(__file__).resolve().parents[1]
TUNE = ROOT / "results/tune"
BIAS_FREE = "BiasFreeMlpPolicy"
#: The change of session 16's rate checks (arm ``True``): the entry's rate decayed linearly to 0 over the budget.
DECAYING = "a rate decaying linearly to 0"
#: The change of session 16's PPO recipe check: rl-zoo3's Pendulum-v1 recipe instead of the linear tasks' default.
PENDULUM_RECIPE = "rl-zoo3's Pendulum-v1 recipe"
#: The change of session 16's KeepBest checks: the best checkpoint on held-out episodes instead of the last iterate.
KEEP_BEST = "KeepBest"
#: The change of session 19's SAC and TD3 budget checks on Laplacian-v0: 8e4 steps instead of the entry's 2e4
#: (SAC) or 4e4 (TD3).
BUDGET_8E4 = "8·10⁴ steps"
#: Digits to superscripts, for the powers of ten in the notes.
SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
#: The change of session 20's SAC study check on SmoothPendulum-v0: the study's best trial instead of the entry.
SAC_SMOOTH_BEST = "the study's best trial"
#: The change of session 23's TD3 rate check on SmoothPendulum-v0: half the tuned rate, constant, instead of the
#: entry's tuned rate decaying linearly to 0 (both at 8e4 steps).
HALF_RATE = "the constant rate 1.234·10⁻³"
#: SB3's SAC rate and entropy target do not depend on the budget: a 4e4-step run's 2e4 checkpoint (its 4th
#: of 8, ``--points 8``) is the state a 2e4-step run ends in.
CHECKPOINT_2E4 = 3


def arm_of(policy: str) -> Callable[[Line], bool | None]:
    """The arm of a line: ``True`` for ``policy``, ``False`` for SB3's MlpPolicy, else skipped."""
    def arm(line: Line) -> bool | None:
        name = line["hp"].get("policy", "MlpPolicy")
        return True if name == policy else False if name == "MlpPolicy" else None
    return arm


bias_free = arm_of(BIAS_FREE)


def _budget_checkpoint(line: Line) -> float | None:
    """The 2e4-step gap of a session-12 4e4-step SAC run (MlpPolicy), else ``None``."""
    if line["hp"].get("n_timesteps") != 40000 or len(line["gaps_at_checkpoints"]) != 7:
        return None
    return float(line["gaps_at_checkpoints"][CHECKPOINT_2E4])


def sac_pairs() -> Pairs:
    """SAC: the check's own runs, with the budget runs' 2e4 checkpoints as MlpPolicy arms where missing."""
    pairs = read_pairs(TUNE / "check_sac_biasfree.jsonl", arm=bias_free, value=final_gap)
    earlier = read_pairs(TUNE / "check_sac_budget_4e4.jsonl", arm=lambda line: False, value=_budget_checkpoint)
    for task, seeds in list(pairs.items()):
        for seed, arms in seeds.items():
            if False not in arms and seed in earlier.get(task, {}):
                arms[False] = earlier[task][seed][False]
    return pairs


def td3_pairs() -> Pairs:
    return read_pairs(TUNE / "check_td3_biasfree.jsonl", arm=bias_free)


def sac2_pairs() -> Pairs:
    return read_pairs(TUNE / "check_sac_biasfree_2.jsonl", arm=bias_free)


def gain_pairs() -> Pairs:
    return read_pairs(TUNE / "check_td3_gainsched.jsonl", arm=arm_of("GainScheduledMlpPolicy"))


def sac3_pairs() -> Pairs:
    return read_pairs(TUNE / "check_sac_biasfree_3.jsonl", arm=bias_free)


def relative_cost(line: Line) -> float:
    """J / J_ref of a check on a task without an exact optimum (its ``final_gap`` is the Monte Carlo gap
    ``(J − J_ref) / J_ref``, which can be negative; the cost ratio cannot)."""
    return 1.0 + float(line["final_gap"])


def decaying_rate(line: Line) -> bool:
    """The arm of a rate check: ``True`` for a rate decaying linearly to 0 (``lin_<x>``), ``False`` for a constant."""
    return str(line["hp"]["learning_rate"]).startswith("lin_")


def pendulum_recipe(line: Line) -> bool | None:
    """The arm of PPO's recipe check: ``True`` for rl-zoo3's Pendulum-v1 recipe (gSDE), ``False`` for the zoo's
    default with SB3's MlpPolicy, ``None`` (skipped) for the default's bias-free arm."""
    if line["hp"].get("use_sde"):
        return True
    return False if line["hp"].get("policy") == "MlpPolicy" else None


def kept_best(line: Line) -> bool | None:
    """The arm of a KeepBest check: ``True`` with the entry's ``callback`` (KeepBest), ``False`` for the entry as it
    is (a constant rate), ``None`` (skipped) for the decaying-rate arm of the rate checks."""
    if line["hp"].get("callback"):
        return True
    return None if decaying_rate(line) else False


def budget(short: int, long: int, long_decays: bool = False) -> Callable[[Line], bool | None]:
    """The arm of a budget check: ``True`` for a KeepBest run of ``long`` steps (with a rate decaying linearly to 0
    if ``long_decays``, else a constant one), ``False`` for a constant-rate one of ``short`` steps (the entry as it
    is), ``None`` (skipped) otherwise."""
    def arm(line: Line) -> bool | None:
        steps, kept, lin = int(line["hp"]["n_timesteps"]), bool(line["hp"].get("callback")), decaying_rate(line)
        if not kept:
            return None
        return True if steps == long and lin == long_decays else False if steps == short and not lin else None
    return arm


def decay(short: int) -> Callable[[Line], bool | None]:
    """The arm of a session-22 rate check: 8·10⁴ steps with a decaying rate against the entry's ``short``."""
    return budget(short, 80000, long_decays=True)


def one_task(task: str, arm: Callable[[Line], bool | None], *names: str) -> Callable[[], Pairs]:
    """The reader of a check on ``task`` alone: its lines in ``results/tune/<name>`` (other tasks' lines, which a
    shared control file holds, are left out)."""
    return lambda: {t: v for t, v in read_pairs(*(TUNE / name for name in names), arm=arm).items() if t == task}


def by_file(task: str, without: str, with_: str) -> Callable[[], Pairs]:
    """The reader of a check on ``task`` whose arms are two files of ``results/tune``: every line of ``without``
    is arm ``False`` and every line of ``with_`` arm ``True`` (two recipes that no one key tells apart)."""
    def pairs() -> Pairs:
        out = read_pairs(TUNE / without, arm=lambda line: False)
        for name, seeds in read_pairs(TUNE / with_, arm=lambda line: True).items():
            for seed, arms in seeds.items():
                out[name][seed].update(arms)
        return {t: v for t, v in out.items() if t == task}
    return pairs


def steps_e(n: int) -> str:
    """A one-digit step count as in file names: 20000 → ``2e4``, 200000 → ``2e5``."""
    k = len(str(n)) - 1
    if n % 10**k:
        raise ValueError(f"n must be one digit times a power of ten, got {n}")
    return f"{n // 10**k}e{k}"


def steps_sci(n: int) -> str:
    """A one-digit step count as in the notes: 80000 → ``8·10⁴``."""
    m, k = steps_e(n).split("e")
    return f"{m}·10{k.translate(SUPERSCRIPT)}"


def budget_check(algo: str, task: str, tag: str, short: int, short_files: tuple[str, ...] = (),
                 long: int = 80000) -> tuple[str, str, str, str, Callable[[], Pairs]]:
    """A budget check (sessions 19, 21, 22 and 23): ``algo``'s entry on ``task`` at ``short`` steps against
    ``long``, seeds 100–105. The short arm is ``short_files``, by default ``check_<algo>_keepbest.jsonl`` (seeds
    100–102) and ``check_<algo>_<tag>_<short>_fresh_seeds.jsonl`` (103–105; ``short`` as ``2e4``), the long arm
    ``check_<algo>_<tag>_budget_<long>.jsonl`` (``long`` as ``8e4``); the summary goes to
    ``results/budget_<algo>_<tag>``, with ``_<long>`` after it unless ``long`` is 8·10⁴."""
    files = short_files or (f"check_{algo}_keepbest.jsonl", f"check_{algo}_{tag}_{steps_e(short)}_fresh_seeds.jsonl")
    stem = f"budget_{algo}_{tag}" + ("" if long == 80000 else f"_{steps_e(long)}")
    return (algo, f"{steps_sci(long)} steps", "seeds 100–105", stem,
            one_task(task, budget(short, long), *files, f"check_{algo}_{tag}_budget_{steps_e(long)}.jsonl"))


def decay_8e4(task: str, tag: str, short: int, *without: str,
              algo: str = "td3") -> tuple[str, str, str, str, Callable[[], Pairs]]:
    """A rate check (sessions 22 and 24): ``algo``'s entry on ``task`` (``short`` steps, constant rate; the lines
    of ``without``) against 8·10⁴ steps with the rate decaying linearly to 0
    (``check_<algo>_<tag>_decay_8e4.jsonl``), seeds 100–105; the summary goes to ``results/decay_<algo>_<tag>``."""
    change = DECAYING if short == 80000 else f"{BUDGET_8E4} with {DECAYING}"
    return (algo, change, "seeds 100–105", f"decay_{algo}_{tag}",
            one_task(task, decay(short), *without, f"check_{algo}_{tag}_decay_8e4.jsonl"))


def relative(arm: Callable[[Line], bool | None], *names: str) -> Callable[[], Pairs]:
    """The reader of a check on a task without an exact optimum: its lines in ``results/tune/<name>``, paired by
    J / J_ref (:func:`relative_cost`)."""
    return lambda: read_pairs(*(TUNE / name for name in names), arm=arm, value=relative_cost)


def kept_and_last(name: str) -> Callable[[], Pairs]:
    """The reader of a KeepBest check whose runs give both arms (``scripts/check_recipe.py`` with the entry's
    ``callback``; :func:`keep_best_check.read_pairs`): J / J_ref of the kept checkpoint (with) and of the last
    iterate (without), from each line."""
    return lambda: read_both_arms(TUNE / name, value=lambda gap: 1.0 + float(gap))


def offset_pairs() -> Pairs:
    return read_pairs(TUNE / "check_td3_affine_default_fresh_seeds.jsonl", TUNE / "check_td3_affine_offset.jsonl",
                      arm=arm_of("OffsetMlpPolicy"))


#: check name → (algorithm, policy, seeds, output stem, reader of its pairs): TD3 and SAC bias-free (session
#: 13), SAC's second bias-free check (BrokenMotor, Smooth), TD3 gain-scheduled and offset (session 14), SAC's
#: third bias-free check (Laplacian, Stochastic; session 15).
CHECKS: dict[str, tuple[str, str, str, str, Callable[[], Pairs]]] = {
    "td3": ("td3", BIAS_FREE, "fresh seeds 103–105", "bias_free_td3", td3_pairs),
    "sac": ("sac", BIAS_FREE, "tuning seeds 100–102", "bias_free_sac", sac_pairs),
    "sac2": ("sac", BIAS_FREE, "tuning seeds 100–102", "bias_free_sac_2", sac2_pairs),
    "sac3": ("sac", BIAS_FREE, "tuning seeds 100–102", "bias_free_sac_3", sac3_pairs),
    "td3-gain": ("td3", "GainScheduledMlpPolicy", "fresh seeds 103–105, `observe_time=True`", "gain_scheduled_td3",
                 gain_pairs),
    "td3-offset": ("td3", "OffsetMlpPolicy", "fresh seeds 103–105", "offset_td3", offset_pairs),
    "sac-balance": ("sac", BIAS_FREE, "tuning seeds 100–102", "rest_shifted_sac",
                    relative(bias_free, "check_sac_balance_rest.jsonl")),
    "td3-balance": ("td3", BIAS_FREE, "fresh seeds 103–105", "rest_shifted_td3",
                    relative(bias_free, "check_td3_balance_fresh_seeds.jsonl")),
    "sac-cartpole": ("sac", BIAS_FREE, "tuning seeds 100–102", "rest_shifted_sac_cartpole",
                     relative(bias_free, "check_sac_cartpole_rest.jsonl")),
    "td3-cartpole": ("td3", BIAS_FREE, "fresh seeds 103–105", "rest_shifted_td3_cartpole",
                     relative(bias_free, "check_td3_cartpole_fresh_seeds.jsonl")),
    "sac-balance-lr": ("sac", DECAYING, "seeds 100–105", "decaying_rate_sac_balance",
                       relative(decaying_rate, "check_sac_balance_linlr.jsonl")),
    "td3-balance-lr": ("td3", DECAYING, "seeds 100–105", "decaying_rate_td3_balance",
                       relative(decaying_rate, "check_td3_balance_linlr.jsonl")),
    "ppo-balance": ("ppo", BIAS_FREE, "seeds 100–105", "rest_shifted_ppo",
                    relative(bias_free, "check_ppo_balance_rest.jsonl")),
    "a2c-balance": ("a2c", BIAS_FREE, "seeds 100–105", "rest_shifted_a2c",
                    relative(bias_free, "check_a2c_balance_rest.jsonl")),
    "ppo-balance-recipe": ("ppo", PENDULUM_RECIPE, "seeds 100–105", "pendulum_recipe_ppo_balance",
                           relative(pendulum_recipe, "check_ppo_balance_rest.jsonl",
                                    "check_ppo_balance_zoo_pendulum.jsonl")),
    "sac-balance-keepbest": ("sac", KEEP_BEST, "seeds 100–105", "keep_best_sac_balance",
                             relative(kept_best, "check_sac_balance_linlr.jsonl", "check_sac_balance_keepbest.jsonl")),
    "td3-balance-keepbest": ("td3", KEEP_BEST, "seeds 100–105", "keep_best_td3_balance",
                             relative(kept_best, "check_td3_balance_linlr.jsonl", "check_td3_balance_keepbest.jsonl")),
    "ppo-balance-keepbest": ("ppo", KEEP_BEST, "seeds 100–105", "keep_best_ppo_balance",
                             relative(kept_best, "check_ppo_balance_zoo_pendulum.jsonl",
                                      "check_ppo_balance_keepbest.jsonl")),
    "sac-swingup-keepbest": ("sac", KEEP_BEST, "seeds 100–105", "keep_best_sac_swingup",
                             kept_and_last("check_sac_swingup_keepbest.jsonl")),
    "sac-laplacian-budget": budget_check("sac", "Laplacian-v0", "laplacian", 20000),
    "td3-laplacian-budget": budget_check("td3", "Laplacian-v0", "laplacian", 40000),
    "td3-affine-budget": budget_check("td3", "AffinePendulum-v0", "affine", 20000),
    "td3-smooth-budget": budget_check("td3", "SmoothPendulum-v0", "smooth", 20000),
    "sac-smooth-budget": budget_check("sac", "SmoothPendulum-v0", "smooth", 20000,
                                      ("check_sac_smooth_2e4_tuning_seeds.jsonl",
                                       "check_sac_smooth_best_fresh_seeds.jsonl")),
    "td3-smooth-decay": decay_8e4("SmoothPendulum-v0", "smooth", 20000, "check_td3_keepbest.jsonl",
                                  "check_td3_smooth_2e4_fresh_seeds.jsonl"),
    "td3-affine-decay": decay_8e4("AffinePendulum-v0", "affine", 80000, "check_td3_affine_budget_8e4.jsonl"),
    "sac-smooth-decay": decay_8e4("SmoothPendulum-v0", "smooth", 80000, "check_sac_smooth_budget_8e4.jsonl",
                                  algo="sac"),
    "td3-laplacian-2e5-budget": budget_check("td3", "Laplacian-v0", "laplacian", 80000,
                                             ("check_td3_laplacian_budget_8e4.jsonl",), long=200000),
    "td3-smooth-rate": ("td3", HALF_RATE, "seeds 100–105", "rate_td3_smooth",
                        by_file("SmoothPendulum-v0", "check_td3_smooth_decay_8e4.jsonl",
                                "check_td3_smooth_halfrate_8e4.jsonl")),
    "sac-smooth-study": ("sac", SAC_SMOOTH_BEST, "fresh seeds 103–105", "study_sac_smooth",
                         by_file("SmoothPendulum-v0", "check_sac_smooth_entry_fresh_seeds.jsonl",
                                 "check_sac_smooth_best_fresh_seeds.jsonl")),
}


def budget_note(algo: str, task: str, entry: str, short: int, without: str = "", long: int = 80000) -> str:
    """The note of a :func:`budget_check` check: ``entry`` describes the zoo's entry for ``task``, ``without``
    where the short arm's lines are (by default ``seeds 100–102 are `check_<algo>_keepbest.jsonl```)."""
    return (f"{algo.upper()} on {task}, the zoo's entry ({entry}) as it is ({steps_sci(short)} steps, KeepBest "
            f"every {steps_sci(short // 10)}; without; {without or f'seeds 100–102 are `check_{algo}_keepbest.jsonl`'}"
            f") and with {steps_sci(long)} steps (KeepBest every {steps_sci(long // 10)}; with), seeds 100–105. Exact "
            "gap = mean episode sum of `info[\"excess_cost\"]` / J* over 100 episodes of the kept checkpoint "
            "(`scripts/check_recipe.py`).")


def decay_note(algo: str, task: str, tag: str, entry: str, rate: str, without: str) -> str:
    """The note of a :func:`decay_8e4` check: ``entry`` describes the zoo's entry for ``task``, ``rate`` its
    constant rate as written in the zoo (``2.468e-3``), ``without`` where the entry's lines are."""
    mantissa, exponent = f"{float(rate):.3e}".split("e")
    shown = f"{mantissa}·10{str(int(exponent)).replace('-', '⁻').translate(SUPERSCRIPT)}"
    return (f"{algo.upper()} on {task}, the zoo's entry ({entry}, constant rate {shown}; without; {without}) and "
            "the same recipe at 8·10⁴ steps (KeepBest every 8·10³) with the rate decaying linearly to 0 "
            f"(`lin_{rate}`; with; `check_{algo}_{tag}_decay_8e4.jsonl`), seeds 100–105. Exact gap = mean episode "
            "sum of `info[\"excess_cost\"]` / J* over 100 episodes of the kept checkpoint (`scripts/check_recipe.py`).")


#: Checks on an exact task with a note of their own (the default note is the bias-free checks').
EXACT_NOTE = {"sac-laplacian-budget": budget_note("sac", "Laplacian-v0", "`BiasFreeMlpPolicy`, target entropy −9",
                                                  20000),
              "td3-laplacian-budget": budget_note("td3", "Laplacian-v0", "`BiasFreeMlpPolicy`, session 14's study's "
                                                  "#19", 40000),
              "td3-affine-budget": budget_note("td3", "AffinePendulum-v0", "`OffsetMlpPolicy`, the default's recipe",
                                               20000),
              "td3-smooth-budget": budget_note("td3", "SmoothPendulum-v0", "`BiasFreeMlpPolicy`, the default's "
                                               "recipe", 20000),
              "sac-smooth-budget": budget_note("sac", "SmoothPendulum-v0", "`BiasFreeMlpPolicy`, session 20's "
                                               "study's #1", 20000,
                                               "seeds 100–102 are `check_sac_smooth_2e4_tuning_seeds.jsonl`"),
              **{f"{algo}-{tag}-decay": decay_note(algo, task, tag, entry, rate, files)
                 for algo, task, tag, entry, rate, files in (
                     ("td3", "SmoothPendulum-v0", "smooth", "`BiasFreeMlpPolicy`, 2·10⁴ steps, KeepBest every 2·10³",
                      "2.468e-3", "`check_td3_keepbest.jsonl`, `check_td3_smooth_2e4_fresh_seeds.jsonl`"),
                     ("td3", "AffinePendulum-v0", "affine", "`OffsetMlpPolicy`, 8·10⁴ steps, KeepBest every 8·10³",
                      "2.468e-3", "`check_td3_affine_budget_8e4.jsonl`"),
                     ("sac", "SmoothPendulum-v0", "smooth", "`BiasFreeMlpPolicy`, session 20's study's #1, 8·10⁴ "
                      "steps, KeepBest every 8·10³", "1.5328679059088937e-4", "`check_sac_smooth_budget_8e4.jsonl`"))},
              "td3-laplacian-2e5-budget": budget_note("td3", "Laplacian-v0", "`BiasFreeMlpPolicy`, session 14's "
                                                      "study's #19", 80000, "`check_td3_laplacian_budget_8e4.jsonl`",
                                                      long=200000),
              "td3-smooth-rate": "TD3 on SmoothPendulum-v0, the zoo's entry (`BiasFreeMlpPolicy`, 8·10⁴ steps, "
                                 "KeepBest every 8·10³, the rate 2.468·10⁻³ decaying linearly to 0; without; "
                                 "`check_td3_smooth_decay_8e4.jsonl`) and the same recipe with the constant rate "
                                 "1.234·10⁻³ (with; `check_td3_smooth_halfrate_8e4.jsonl`), seeds 100–105. Exact "
                                 "gap = mean episode sum of `info[\"excess_cost\"]` / J* over 100 episodes of the "
                                 "kept checkpoint (`scripts/check_recipe.py`).",
              "sac-smooth-study": "SAC on SmoothPendulum-v0, fresh seeds 103–105, 2·10⁴ steps, KeepBest every "
                                  "2·10³ steps on 20 episodes in both arms: the zoo's entry (`BiasFreeMlpPolicy`, "
                                  "`train_freq` 1, rate 10⁻³; without; `check_sac_smooth_entry_fresh_seeds.jsonl`) "
                                  "and the best trial of the study `sac_SmoothPendulum-v0_20000_3seeds_100eps` "
                                  "with the same actor (with; `check_sac_smooth_best_fresh_seeds.jsonl`). Exact "
                                  "gap = mean episode sum of `info[\"excess_cost\"]` / J* over 100 episodes of "
                                  "the kept checkpoint (`scripts/check_recipe.py`)."}
#: Rules with more than "mean below 0" (``paired_check.summarise``'s options), each written before its runs.
RULE: dict[str, dict[str, Any]] = {**{name: {"min_pairs_better": 5} for name in CHECKS
                                     if name.endswith(("-budget", "-decay", "-rate"))},
                                  "sac-smooth-study": {"by_mean": True}}
_BALANCE_J = ("J / J_iLQR = mean episode cost over 100 episodes of the final policy / 0.06295 (iLQR's in the gap "
              "table; `scripts/check_recipe.py --reference-cost`).")
#: Checks on a task without an exact optimum: the paired value is the mean episode cost over iLQR's.
RELATIVE_COST = {"sac-balance": "SAC on PendulumBalance-v0, the zoo's entry (session 3's recipe, 5·10³ steps) with "
                                "SB3's `MlpPolicy` (without) and with `BiasFreeMlpPolicy` and `rest_observation="
                                "[1, 0, 0]` (the upright at rest; `lqr_gym.rl.policies`), tuning seeds 100–102. "
                                "J / J_iLQR = mean episode cost over 100 episodes of the final policy / 0.06295 "
                                "(iLQR's in the gap table; `scripts/check_recipe.py --reference-cost`).",
                "td3-balance": "TD3 on PendulumBalance-v0, fresh seeds 103–105, 2·10⁴ steps: the zoo's default "
                               "(SB3's `MlpPolicy`; without) and the best trial, #15, of the study "
                               "`td3_PendulumBalance-v0_20000_3seeds_100eps` (`BiasFreeMlpPolicy` with "
                               "`rest_observation=[1, 0, 0]`; with). J / J_iLQR = mean episode cost over 100 "
                               "episodes of the final policy / 0.06295 (iLQR's in the gap table; "
                               "`scripts/check_recipe.py --reference-cost`).",
                "sac-cartpole": "SAC on CartPoleBalance-v0, the zoo's entry (session 3's recipe, 5·10³ steps) "
                                "with SB3's `MlpPolicy` (without) and with `BiasFreeMlpPolicy` and "
                                "`rest_observation=[0, 0, 1, 0, 0]` (the upright at rest), tuning seeds 100–102. "
                                "J / J_iLQR = mean episode cost over 100 episodes of the final policy / 0.08149 "
                                "(iLQR's in the gap table).",
                "td3-cartpole": "TD3 on CartPoleBalance-v0, fresh seeds 103–105, 2·10⁴ steps: the zoo's default "
                                "(SB3's `MlpPolicy`; without) and the best trial, #11, of the study "
                                "`td3_CartPoleBalance-v0_20000_3seeds_100eps` (`BiasFreeMlpPolicy` with "
                                "`rest_observation=[0, 0, 1, 0, 0]`; with). J / J_iLQR = mean episode cost over 100 "
                                "episodes of the final policy / 0.08149 (iLQR's in the gap table).",
                "sac-balance-lr": "SAC on PendulumBalance-v0, the zoo's entry (the rest-shifted bias-free actor, "
                                  "5·10³ steps) with its constant rate 10⁻³ (without) and the same rate decayed "
                                  f"linearly to 0 (`lin_1e-3`; with), seeds 100–105. {_BALANCE_J}",
                "td3-balance-lr": "TD3 on PendulumBalance-v0, the zoo's entry (the study's #15, 2·10⁴ steps) with "
                                  "its constant rate 9.05·10⁻⁴ (without) and the same rate decayed linearly to 0 "
                                  f"(with), seeds 100–105. {_BALANCE_J}",
                "ppo-balance": "PPO on PendulumBalance-v0, the zoo's default (10⁵ steps) with SB3's `MlpPolicy` "
                               "(without) and with `BiasFreeMlpPolicy` and `rest_observation=[1, 0, 0]` (with), "
                               f"seeds 100–105. {_BALANCE_J}",
                "a2c-balance": "A2C on PendulumBalance-v0, the zoo's default (10⁵ steps) with SB3's `MlpPolicy` "
                               "(without) and with `BiasFreeMlpPolicy` and `rest_observation=[1, 0, 0]` (with), "
                               f"seeds 100–105. {_BALANCE_J}",
                "ppo-balance-recipe": "PPO on PendulumBalance-v0, seeds 100–105: the zoo's default (the linear "
                                      "tasks' recipe, SB3's `MlpPolicy`, 10⁵ steps; without; the MlpPolicy arm "
                                      "of `check_ppo_balance_rest.jsonl`) and rl-zoo3's Pendulum-v1 recipe "
                                      "(gSDE, γ = 0.9, 4 envs × 1024-step rollouts, 10 epochs, rate 10⁻³; the "
                                      f"zoo's PendulumSwingUp-v0 entry) at 3·10⁵ steps (with). {_BALANCE_J}",
                **{f"{a}-balance-keepbest": f"{a.upper()} on PendulumBalance-v0, the zoo's entry as it is (without; "
                                            f"`{w}`) and with `callback: KeepBest(eval_freq = budget / 10, "
                                            "n_eval_episodes = 10)` (with: the checkpoint with the lowest mean "
                                            "cost on 10 held-out selection episodes, 22,000 selection steps per "
                                            f"run), seeds 100–105. {_BALANCE_J}"
                   for a, w in (("sac", "check_sac_balance_linlr.jsonl"), ("td3", "check_td3_balance_linlr.jsonl"),
                                ("ppo", "check_ppo_balance_zoo_pendulum.jsonl"))},
                "sac-swingup-keepbest": "SAC on PendulumSwingUp-v0, the zoo's entry (8·10⁴ steps, exploring starts "
                                        "x0_std = 2 in the training env only): its last iterate (without) and the "
                                        "checkpoint kept by `callback: KeepBest(eval_freq = 8000, n_eval_episodes "
                                        "= 10)` (with: the lowest mean cost on 10 held-out selection episodes from "
                                        "the task's own start, 11,000 selection steps per run), both from one run "
                                        "per seed, seeds 100–105. J / J_iLQR = mean episode cost over 100 episodes "
                                        "/ 405.97 (iLQR's in the gap table; `scripts/check_recipe.py "
                                        "--reference-cost`)."}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checks", nargs="+", default=list(CHECKS), choices=list(CHECKS))
    args = ap.parse_args()
    for check in args.checks:
        algo, policy, seeds, stem, pairs = CHECKS[check]
        summary = summarise(pairs(), **RULE.get(check, {}))
        if check in EXACT_NOTE:
            text = markdown(summary, change=policy, script="scripts/bias_free_check.py", gap_note=EXACT_NOTE[check])
        elif check in RELATIVE_COST:
            change = policy if policy in (DECAYING, PENDULUM_RECIPE, KEEP_BEST) else f"{policy} (rest-shifted)"
            text = markdown(summary, change=change, script="scripts/bias_free_check.py",
                            gap_note=RELATIVE_COST[check], quantity="J / J_iLQR", as_text=lambda v: f"{v:.4g}")
        else:
            text = markdown(summary, change=policy, script="scripts/bias_free_check.py",
                            gap_note=f"{algo.upper()}, the zoo's entry per task with SB3's `MlpPolicy` (without) "
                                     f"and with `{policy}` (`lqr_gym.rl.policies`), 2·10⁴ steps, {seeds}. Exact "
                                     "gap = mean episode sum of `info[\"excess_cost\"]` / J* over 100 episodes of "
                                     "the final policy (`scripts/check_recipe.py`).")
        print(f"## {check}\n")
        write(summary, text, ROOT / f"results/{stem}")


if __name__ == "__main__":
    main()
