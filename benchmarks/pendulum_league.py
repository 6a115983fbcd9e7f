"""Issue 6's league targets, over the first ``--episodes`` (20) episodes on the same seeds:

* MPRL's safety violations ≤ 10 % of Q-L's;
* MPRL's mean reward per episode ≥ Q-L's;
* pure MPC: zero safety violations.

It runs :func:`tournaments.competitions.league.run_league` (what ``arena pendulum`` runs) for ``mprl``, ``ql`` and
``mpc`` (or ``--mprl SPEC`` for another MPRL configuration, e.g. ``"mprl(controller=mpc)"``), prints
each player's summary and PASS/FAIL per target.

    .venv/bin/python benchmarks/pendulum_league.py [--episodes 20] [--seeds 5] [--seed 0] [--mprl mprl]
"""

from __future__ import annotations

import argparse

from arena.worlds.pendulum.physics import DEFAULT_MAX_STEPS
from tournaments.competitions.league import league_config, league_store, run_league


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--mprl", default="mprl", help="the MPRL spec to compare")
    args = parser.parse_args()
    config = league_config([args.mprl, "ql", "mpc"], args.episodes, args.seeds, args.seed, DEFAULT_MAX_STEPS)
    with league_store(None) as store:
        result = run_league(config, store)
    for player in result.players:
        summary = player.summary()
        ci = summary["reward_ci95"]
        print(
            f"{player.spec:24s} reward {summary['mean_reward']:+8.1f} ± {ci if ci is not None else float('nan'):6.1f}"
            f"  band {100 * summary['band_share']:5.1f}%  violations {summary['violations']:6d}"
            f"  falls {summary['falls']:4d}  first clean {summary['first_clean_episode']}"
        )
    mprl, ql, mpc = result.players
    ratio = mprl.violations / ql.violations if ql.violations else float("inf")
    targets = [
        (f"MPRL violations ≤ 10% of Q-L's ({mprl.violations} vs {ql.violations}: {100 * ratio:.1f}%)", ratio <= 0.10),
        (
            f"MPRL mean reward ≥ Q-L's ({mprl.reward()[0]:+.1f} vs {ql.reward()[0]:+.1f})",
            mprl.reward()[0] >= ql.reward()[0],
        ),
        (f"MPC zero violations ({mpc.violations})", mpc.violations == 0),
    ]
    for text, passed in targets:
        print(f"{'PASS' if passed else 'FAIL'}  {text}")


if __name__ == "__main__":
    main()
