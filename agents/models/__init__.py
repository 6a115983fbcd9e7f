"""The paper's models of Pong's physics ("Implementing MPC"): the ball and the own paddle."""
