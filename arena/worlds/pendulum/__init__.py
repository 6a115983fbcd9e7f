"""The paper's inverted pendulum: a pole on a cart (:mod:`.physics`), speed-commanded or, as in the authors'
code, pushed with ±125 N, as a Gymnasium env (:class:`~arena.worlds.pendulum.env.CartPendulum`,
``arena/CartPendulum-v0``)."""
