"""Input devices turned into one control model; pygame only in the event adapter."""
