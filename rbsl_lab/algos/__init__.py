"""The algorithms, one module per paper concept.

``relabel`` (eq. 6), ``weights`` (eq. 7 and the TD3+BC term of eq. 8), ``cost_critic`` (eq. 9),
``recovery`` (Q_r's negative-action penalty, eq. 10), ``switching`` (eq. 5); ``nets`` and
``batch`` serve them; ``goal_policy`` (GCSL, WGCSL, RbSL's pi_g), ``recovery_policy`` (RbSL's
pi_r, Q_r, Q_C) and ``agent`` assemble them; ``config`` holds every switch, the presets and the
paper/release variants.
"""
