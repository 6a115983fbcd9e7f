"""Model predictive control: the two QPs (:mod:`~agents.mpc.paddle_qp` for Pong's paddle,
:mod:`~agents.mpc.cartpole_qp` for the cart-pendulum) and the pure-MPC player (:mod:`~agents.mpc.player`)."""
