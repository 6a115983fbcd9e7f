"""Shared fixtures: real emulator envs, closed after each test; one torch thread for a module's tests; one
finished tournament's results file for the tests that read it. The slow tests are marked here."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
import torch


def pytest_configure(config: pytest.Config) -> None:
    """pytest-xdist's workers start with ``COLUMNS=80`` in their environment, and a Rich console fixes its
    width to ``COLUMNS`` when it is made: the CLI's consoles, made once at import, would ignore the width a
    test gives its command. Without it they read ``COLUMNS`` at each print, as in a plain run. (The CLI is
    first imported after this, by the test modules; this file's fixtures import it when they run.)"""
    os.environ.pop("COLUMNS", None)


@pytest.fixture
def arena_env():
    from arena.worlds.pong.two_player import PongArena

    env = PongArena(obs_type="dict")
    yield env
    env.close()


@pytest.fixture
def cpu_env():
    from arena.worlds.pong.vs_cpu import PongVsCPU

    env = PongVsCPU(obs_type="dict")
    yield env
    env.close()


@pytest.fixture(scope="module")
def one_torch_thread() -> Iterator[None]:
    """One intra-op thread, as the training command uses (small networks on a shared CPU run fastest), for
    the module's tests (``pytestmark = pytest.mark.usefixtures("one_torch_thread")``)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="session")
def results_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished tournament of three players (a pair with cpu too), read by the tests that take it; a test
    that changes it changes a copy (:func:`tests.helpers.copy_of`)."""
    from tests.helpers import ONE_QUICK_GAME, arena

    db = tmp_path_factory.mktemp("results") / "t.db"
    result = arena("tournament", "--agents", "tracker,random,cpu", *ONE_QUICK_GAME, "--db", db)
    assert result.exit_code == 0, result.output
    return db


# The tests `make test-fast` leaves out (pytest -m "not slow"): whole files, or single tests of a file whose
# other tests are fast, that play whole games, train, or run the CLI in subprocesses. `make test` runs all.
SLOW_FILES = frozenset(
    {
        "test_ablation.py",
        "test_atomic_outputs.py",
        "test_bad_values.py",
        "test_batch_outputs.py",
        "test_batch_run.py",
        "test_batched_training.py",
        "test_checkpoint_keys.py",
        "test_cli.py",
        "test_canonical_specs.py",
        "test_cli_conventions.py",
        "test_clients.py",
        "test_dqn.py",
        "test_env_conformance.py",
        "test_experiment_resume.py",
        "test_fair_seats.py",
        "test_hostile_runtime.py",
        "test_long_games.py",
        "test_file_validation.py",
        "test_forged_files.py",
        "test_observation_equivalence.py",
        "test_order_independent_statistics.py",
        "test_partials_and_replay.py",
        "test_pendulum_league.py",
        "test_pinned_results.py",
        "test_ray_cluster.py",
        "test_resume_kill.py",
        "test_results_file_identity.py",
        "test_serve.py",
        "test_serve_browser.py",
        "test_store_races.py",
        "test_supervised.py",
        "test_tournament_cli.py",
        "test_tournament_executors.py",
        "test_tournament_kill.py",
        "test_trained_players.py",
        "test_trainer.py",
        "test_training.py",
        "test_video_output.py",
    }
)
SLOW_TESTS = frozenset(
    {
        "tests/test_batch_config.py::test_cli_refuses_a_bad_config_with_one_line_and_exit_code_2",
        "tests/test_env_batch.py::test_one_group_is_the_loop_of_one_batch_of_all_games",
        "tests/test_learned_values.py::test_a_league_whose_player_diverges_stops_in_one_line_and_stores_no_checkpoint_of_it",
        "tests/test_env_batch.py::test_the_worker_plays_the_games_the_envs_in_this_process_play",
        "tests/test_env_batch.py::test_two_groups_in_a_worker_learn_bit_for_bit_as_two_groups_in_this_process",
        "tests/test_match.py::test_matches_against_the_cpu_use_the_single_player_env",
        "tests/test_match.py::test_same_seed_gives_identical_results_and_another_seed_differs",
        "tests/test_mpc.py::test_paddle_gain_identified_from_the_real_emulator_is_close_to_the_documented_one",
        "tests/test_mprl_plus.py::test_alpha_0_freezes_mprl_plus_and_a_short_seeded_run_learns_where_staying_lost",
        "tests/test_openings.py::test_a_stored_game_replays_from_its_opening_exactly",
        "tests/test_openings.py::test_a_tournament_plays_game_pairs_and_counts_distinct_games",
        "tests/test_openings.py::test_games_without_a_point_count_as_one_only_if_they_are_the_same_game",
        "tests/test_openings.py::test_replays_do_not_narrow_a_confidence_interval",
        "tests/test_openings.py::test_the_same_opening_seed_gives_the_same_games",
        "tests/test_openings.py::test_training_keeps_the_papers_protocol_by_default_and_takes_openings_as_an_option",
        "tests/test_openings.py::test_without_openings_deterministic_players_replay_one_game_and_with_them_they_do_not",
        "tests/test_output_folders.py::test_a_batch_refuses_a_folder_it_did_not_make_unless_it_is_empty",
        "tests/test_output_folders.py::test_a_killed_batch_leaves_only_whole_files_and_its_rerun_clears_what_it_left",
        "tests/test_pendulum_actuator.py::test_arena_pendulum_plays_the_authors_actuator",
        "tests/test_pendulum_players.py::test_dqn_plays_the_pendulum_untrained_and_learns_from_real_transitions",
        "tests/test_pendulum_players.py::test_pendulum_dqn_checkpoints_fit_only_the_pendulum",
        "tests/test_perception.py::test_ball_position_matches_ram_on_both_sides",
        "tests/test_pixels_off.py::test_the_game_loop_gives_pixels_to_a_player_that_reads_them_and_refuses_one_that_did_not_say",
    }
)


# The tests that start Ray, which play one after another in one pytest-xdist worker (`make test` runs
# --dist loadgroup): a Ray started by one of them is found by another's lookup of a running cluster.
RAY_TESTS = ("tests/test_ray_cluster.py", "tests/test_tournament_executors.py::test_ray_backend")


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    """One visible line, even with ``-q``, where the browser tests cannot run (``.ci/run`` installs Chromium
    where it is missing)."""
    from tests.browser import missing_browser

    missing = missing_browser()
    if missing is not None:
        terminalreporter.write_line(f"browser tests skipped: {missing}", yellow=True)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark the tests of :data:`SLOW_FILES` and :data:`SLOW_TESTS` (node ids without parameters) ``slow``,
    and put those of :data:`RAY_TESTS` in one xdist group."""
    for item in items:
        if item.path.name in SLOW_FILES or item.nodeid.partition("[")[0] in SLOW_TESTS:
            item.add_marker(pytest.mark.slow)
        if item.nodeid.startswith(RAY_TESTS):
            item.add_marker(pytest.mark.xdist_group("ray"))
