"""Gymnasium environments people demonstrate in; numpy and pymunk only, never pygame."""
