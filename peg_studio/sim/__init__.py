"""World-independent simulation machinery: the drawing canvas, strict env configs, the
synthetic-demonstrator loop; numpy only, never pygame. The worlds themselves (their envs)
live in `peg_studio.worlds`.
"""
