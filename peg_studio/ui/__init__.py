"""The studio: the pygame application built on the other layers."""
