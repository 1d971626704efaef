"""The camera gate: opens and closes camera -> detector connections (Juel et al. 2020, sec. 3.1)."""
