"""Built-in cases: the exact test systems and the machine models; each module registers itself."""
from . import oscillator, pendulum  # noqa: F401

for _optional in ("crane", "excavator", "random_tree"):
    try:
        __import__(f"{__name__}.{_optional}")
    except ModuleNotFoundError as _exc:
        if _exc.name != f"{__name__}.{_optional}":
            raise
