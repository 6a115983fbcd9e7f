"""The paper's inverted pendulum: a pole on a speed-commanded cart (:mod:`.physics`) as a Gymnasium env
(:class:`~arena.worlds.pendulum.env.CartPendulum`, ``arena/CartPendulum-v0``)."""
