"""Studies: protocols, participants and their counterbalanced block orders, the crash-safe
study log, headless pilots and the exported dataset. Never imports pygame."""
