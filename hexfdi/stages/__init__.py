"""Stage entry points: the ``run(cfg)`` functions behind ``hexfdi <stage>`` and the workflow's
jobs, and the only place of their file I/O and disk caches; the domain packages they call
(hexfdi/sim, …) stay pure (tests/test_import_rules.py)."""
