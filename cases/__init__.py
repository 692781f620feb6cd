"""Built-in cases: the exact test systems and the machine models, one module each.

Every module of this package is imported by :func:`harness.case.get_case` (nothing lists them) and
registers its case with :func:`harness.case.register_case`."""
