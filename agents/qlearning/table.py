"""A sparse tabular Q-function and its file format (the paper's Q-learning, eq. 2).

The paper's Pong state (ball x, ball y, ball velocity x and y, own paddle y) would make a dense
table of about 205 M entries; only the states actually visited are stored here. States are tuples
of ints; an unseen state has Q = 0 for every action, the paper's initial matrix.

File format (``.npz``, written by :meth:`QTable.save`): ``header`` is a JSON string
``{"format": "mprl-arena-qtable", "version": 1, "n_actions", "state_dim", "alpha", "gamma", ...}``
plus whatever the caller adds (the agent name); ``states`` is an int64 array (n, state_dim) and
``values`` a float64 array (n, n_actions), row i holding Q(states[i], ·).
"""

from __future__ import annotations

import json
import math
import sys
import zipfile
import zlib
from collections.abc import Collection
from pathlib import Path
from typing import Any

import numpy as np

from agents.base import CheckpointError, DivergenceError
from arena.core.files import atomic_writer, parse_json

State = tuple[int, ...]
FORMAT, VERSION = "mprl-arena-qtable", 1


class QTable:
    """Q(s, a) for the visited states, updated with eq. 2: Q ← (1−α)Q + α[r + γ·max_a Q(s′, a)]."""

    def __init__(
        self,
        n_actions: int,
        alpha: float = 0.7,
        gamma: float = 0.7,
        tie_action: int | None = None,
        owner: str = "Q-learning",
    ) -> None:
        """``owner``: the player the table learns for, as an update that diverges names it."""
        if tie_action is not None and not 0 <= tie_action < n_actions:
            raise ValueError(f"tie_action {tie_action} is not one of the {n_actions} actions")
        self.n_actions, self.alpha, self.gamma = n_actions, alpha, gamma
        self.tie_action, self.owner = tie_action, owner
        self.updates = 0  # eq. 2's updates since the table was made or loaded
        self._rows: dict[State, int] = {}
        self._values = np.zeros((1024, n_actions))
        self._zeros = np.zeros(n_actions)
        self._zeros.flags.writeable = False

    def __len__(self) -> int:
        return len(self._rows)

    def states(self) -> list[State]:
        """The states with a row, in the order they were first updated."""
        return list(self._rows)

    def values(self, state: State) -> np.ndarray:
        """Q(state, ·) (read-only zeros for a state never updated)."""
        row = self._rows.get(state)
        return self._zeros if row is None else self._values[row]

    def greedy(self, state: State, rng: np.random.Generator, epsilon: float = 0.0) -> int:
        """argmax_a Q(state, a), ties broken uniformly with ``rng`` (or towards :attr:`tie_action` when it is
        among the tied best); with probability ``epsilon`` a uniformly random action instead (the paper
        uses ε = 0)."""
        if epsilon > 0 and rng.random() < epsilon:
            return int(rng.integers(self.n_actions))
        values = self.values(state)
        best = np.flatnonzero(values == values.max())
        if len(best) == 1:
            return int(best[0])
        if self.tie_action is not None and self.tie_action in best:
            return self.tie_action
        return int(rng.choice(best))

    def update(self, state: State, action: int, reward: float, next_state: State | None) -> float:
        """Eq. 2 for one transition; ``next_state=None`` means the episode ended there (no bootstrap).
        Returns the new Q(state, action). With α = 0 eq. 2 is the identity: nothing is written, not even
        a row of zeros, so a table that does not learn stays exactly as it was (``mprl(alpha=0)``). An update
        whose value would be NaN or infinite raises :class:`~agents.base.DivergenceError` naming the owner,
        the update, the state and the values that made it, and writes nothing."""
        if self.alpha == 0:
            return float(self.values(state)[action])
        self.updates += 1
        future = 0.0 if next_state is None else float(self.values(next_state).max())
        old = float(self.values(state)[action])
        new = (1 - self.alpha) * old + self.alpha * (reward + self.gamma * future)  # floats: inf, not an error
        if not math.isfinite(new):
            raise DivergenceError(
                f"{self.owner}: update {self.updates} of its Q-table would make Q({state}, {action}) {new} "
                f"(eq. 2 with reward {reward:g}, α={self.alpha:g}, γ={self.gamma:g} from Q={old:g}, "
                f"max Q(s′)={future:g}); learned values must stay finite"
            )
        row = self._row(state)  # first: it may grow the value array, which the assignment must see
        self._values[row, action] = new
        return float(new)

    def _row(self, state: State) -> int:
        row = self._rows.get(state)
        if row is None:
            row = self._rows[state] = len(self._rows)
            if row == len(self._values):
                self._values = np.concatenate([self._values, np.zeros_like(self._values)])
        return row

    @property
    def nbytes(self) -> int:
        """Memory held by the table: the value array, the index and its state tuples."""
        keys = sum(sys.getsizeof(state) + sum(map(sys.getsizeof, state)) for state in self._rows)
        return self._values.nbytes + sys.getsizeof(self._rows) + keys

    def save(self, path: str | Path, flagged: Collection[State] = (), **header: Any) -> None:
        """Write the table in the format of the module docstring; ``header`` adds fields (e.g. agent), and
        ``flagged`` marks states of the table that the caller keeps a set of (MPRL: the shaped ones)."""
        states = np.zeros((0, 0), np.int64)  # an empty table has no state dimension to reshape to
        if self._rows:
            states = np.array(self.states(), dtype=np.int64).reshape(len(self._rows), -1)
        flags = np.array(sorted(self._rows[state] for state in flagged), dtype=np.int64)
        meta = {
            "format": FORMAT,
            "version": VERSION,
            "n_actions": self.n_actions,
            "state_dim": states.shape[1] if len(states) else 0,
            "alpha": self.alpha,
            "gamma": self.gamma,
        }
        with atomic_writer(path) as file:  # a file object: np.savez would otherwise append ".npz"
            np.savez_compressed(
                file,
                header=json.dumps(meta | header),
                states=states,
                values=self._values[: len(self._rows)],
                flagged=flags,
            )

    @classmethod
    def load(cls, path: str | Path, **expected: Any) -> tuple[QTable, dict[str, Any], set[State]]:
        """Read a table written by :meth:`save`, with its header and flagged states. Every ``expected`` header
        field (e.g. ``agent="mprl"``, ``n_actions=3``) must match; a missing, corrupt or mismatched file
        raises CheckpointError."""
        _check_arrays(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                header = parse_json(str(data["header"]))
                states, values = data["states"], data["values"]
                flags = data["flagged"] if "flagged" in data.files else np.zeros(0, np.int64)  # older files: none
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as error:
            # a truncated or byte-flipped file fails in zipfile (BadZipFile, EOFError) or zlib
            raise CheckpointError(f"cannot read Q-table {path}: corrupt or not a Q-table ({error})") from error
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            raise CheckpointError(f"{path} is not an MPRL Arena Q-table")
        if header.get("version") != VERSION:
            raise CheckpointError(f"{path} has Q-table format version {header.get('version')}, expected {VERSION}")
        for key, value in expected.items():
            if header.get(key) != value:
                raise CheckpointError(f"{path} was saved with {key}={header.get(key)!r}, expected {value!r}")
        _check_contents(path, header, states, values, flags)
        table = cls(header["n_actions"], header["alpha"], header["gamma"])
        for state, row in zip(map(tuple, states.tolist()), values, strict=True):
            index = table._row(state)  # first: it may grow the value array, which the assignment must see
            table._values[index] = row
        return table, header, {tuple(states[row].tolist()) for row in flags.tolist()}


MAX_TABLE_BYTES = 4 << 30  # the most one array of a Q-table may hold once loaded


def _check_arrays(path: str | Path) -> None:
    """Refuse, before any array is allocated, a file that is not a Q-table's ``.npz`` (a text file, for one)
    or one of whose arrays (every member: the header's JSON string too) has a header that declares more than
    :data:`MAX_TABLE_BYTES`, or more than its compressed bytes can hold (deflate packs at most 1032 bytes into
    one): a forged header must not allocate terabytes."""
    try:
        if not zipfile.is_zipfile(path):
            raise CheckpointError(f"cannot read Q-table {path}: not an .npz file (a Q-table is one)")
        with zipfile.ZipFile(path) as archive:
            for member in archive.infolist():
                with archive.open(member) as file:
                    version = np.lib.format.read_magic(file)
                    read = (
                        np.lib.format.read_array_header_1_0
                        if version == (1, 0)
                        else np.lib.format.read_array_header_2_0
                    )
                    shape, _, dtype = read(file)
                size = int(np.prod(shape, dtype=object)) * dtype.itemsize
                if size > MAX_TABLE_BYTES or size > 1032 * member.compress_size + 1024:
                    raise CheckpointError(
                        f"{path} is corrupt: {member.filename} declares {size} bytes ({shape} of {dtype}), more than "
                        "a Q-table's file can hold"
                    )
    except CheckpointError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as error:
        raise CheckpointError(f"cannot read Q-table {path}: corrupt or not a Q-table ({error})") from error


def _check_contents(path: str | Path, header: dict[str, Any], states: Any, values: Any, flags: Any) -> None:
    """Refuse a Q-table whose header or arrays do not describe a table (:class:`CheckpointError`): a forged
    or corrupted file must fail when it is opened, not in the middle of a game."""

    def corrupt(problem: str) -> CheckpointError:
        return CheckpointError(f"{path} is corrupt: {problem}")

    def is_int(value: Any) -> bool:
        return isinstance(value, int) and not isinstance(value, bool)

    n_actions, state_dim = header.get("n_actions"), header.get("state_dim")
    if not is_int(n_actions) or n_actions < 1:
        raise corrupt(f"n_actions={n_actions!r} is not a positive int")
    if not is_int(state_dim) or state_dim < 0:
        raise corrupt(f"state_dim={state_dim!r} is not a non-negative int")
    for key in ("alpha", "gamma"):
        value = header.get(key)
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
            raise corrupt(f"{key}={value!r} is not a number in [0, 1]")
    arrays = {"states": (states, np.integer, 2), "values": (values, np.floating, 2), "flagged": (flags, np.integer, 1)}
    for name, (array, kind, dimensions) in arrays.items():
        if not isinstance(array, np.ndarray) or not np.issubdtype(array.dtype, kind) or array.ndim != dimensions:
            raise corrupt(f"its {name} are not a {dimensions}-D array of {kind.__name__}s")
    if len(states) and states.shape[1] != state_dim:
        raise corrupt(f"its states have {states.shape[1]} dimensions, the header says {state_dim}")
    if values.shape != (len(states), n_actions):
        raise corrupt(f"{len(states)} states but values of shape {values.shape}")
    if not np.isfinite(values).all():
        raise corrupt("some Q-values are NaN or infinite")
    if len({tuple(row) for row in states.tolist()}) != len(states):
        raise corrupt("a state appears twice")
    if flags.size and (flags.min() < 0 or flags.max() >= len(states)):
        raise corrupt(f"flagged rows outside its {len(states)} states")
