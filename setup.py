"""Package discovery that pyproject.toml cannot express: the top-level ``tui/`` folder ships as ``rbsl_lab.tui``.

Everything else about the build is in pyproject.toml.
"""

from setuptools import find_packages, setup

setup(
    packages=[
        *find_packages(include=["rbsl_lab", "rbsl_lab.*"]),
        "rbsl_lab.tui",
        *(f"rbsl_lab.tui.{name}" for name in find_packages("tui")),
    ],
    package_dir={"rbsl_lab.tui": "tui"},
)
