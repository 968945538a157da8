"""tamp-core: task and motion planning in clutter."""

__version__ = "0.1.0"
