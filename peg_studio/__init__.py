"""PeG Studio: learning performance graphs from demonstrations scored with STL."""

__version__ = "0.1.0"
