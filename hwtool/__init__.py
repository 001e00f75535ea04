"""hwtool: authoring and conversion toolchain for HoloWeb worlds."""

__version__ = "0.1.0"
