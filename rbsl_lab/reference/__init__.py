"""Reference data shipped with the package: the paper's Table I (success, cost return)."""
