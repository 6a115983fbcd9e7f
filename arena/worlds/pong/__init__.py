"""Atari Pong on the real ALE: two players on PettingZoo (:class:`~arena.worlds.pong.two_player.PongArena`,
parallel, and :class:`~arena.worlds.pong.turns.PongArenaAEC`, in turns; both seat-fair by default) or one
against the Atari's CPU on Gymnasium (:class:`~arena.worlds.pong.vs_cpu.PongVsCPU`).

Both give every player the interface of the right-hand (green) paddle:

* **actions** ``Discrete(3)``: stay, up, down, with automatic serving (:mod:`.actions`);
* **observations** the egocentric frame, the paper's perception features, or both, by ALE's ``obs_type``
  (:mod:`.observation`, :mod:`.perception`);
* **reward and episode end** a point is ±1, a game ends at ``points_to_win`` or is truncated by the step
  cap; infos hold numbers only (:mod:`.scoreboard`).

:mod:`arena.pong_v0` makes the two-player envs in PettingZoo's style.

The paper's models of Pong's physics, which MPC plans with, are here too: the ball (:mod:`.ball`) and
the own paddle (:mod:`.paddle`).
"""
