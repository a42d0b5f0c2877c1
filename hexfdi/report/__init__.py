"""Study report: Table 4 beside the paper's values, the paper's figures, an honest analysis.

Pure modules (no file I/O, no MLflow; tests/test_edge_rules.py):

- :mod:`hexfdi.report.table4`: Table 4 sets, pooling (via hexfdi.monitor.metrics), the paper's
  reference values, Markdown/CSV rendering; :mod:`hexfdi.report.training`: Tables 2 and 3;
- :mod:`hexfdi.report.catalogue`: the figure catalogue, one entry per figure (id, scenario
  selection, caption, plotting function);
- :mod:`hexfdi.report.figures`: pure figure functions (DataFrames in, matplotlib Figure out);
- :mod:`hexfdi.report.analysis`: the study's frames, scoring, scenario selection, the analysis;
- :mod:`hexfdi.report.rendering`: the content of every output file (text, PNG/PDF bytes).

The stage ``hexfdi report`` (reads the study folder, writes ``reports/<study>/``, logs to MLflow)
is :mod:`hexfdi.stages.report`. :mod:`hexfdi.report.diagnosers` and
:mod:`hexfdi.report.fidelity` are stand-alone studies with their own ``main``/``run``, so they read
and write files themselves.
"""
