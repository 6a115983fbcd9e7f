"""MPRL Arena: worlds (Pong, the inverted pendulum), the paper's perception, and the ``arena`` CLI."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("mprl-arena")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+source"
