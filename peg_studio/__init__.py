"""PeG Studio: learning performance graphs from demonstrations scored with STL.

Importing the package registers every world's envs with gymnasium (string entry points:
no env module is imported until an env is made), so `gymnasium.make("peg_studio/Car2D-v0")`
works after `import peg_studio`, and `gymnasium.make("peg_studio:peg_studio/Car2D-v0")`
(any `peg_studio` module before the colon) works without it.
"""

from peg_studio.worlds import register_envs

__version__ = "0.1.0"

register_envs()
