"""Studies: one base case run over a sweep of field values, each run measured against
reference data, reported as a table and a plot of error against run time.

- :mod:`~engine.study.spec`: the study file's schema;
- :mod:`~engine.study.members`: the sweep expanded into member cases, checked before any runs;
- :mod:`~engine.study.metrics`: what is measured in each member's results;
- :mod:`~engine.study.table`: rows, the Pareto front, the plot;
- :mod:`~engine.study.local`: members run side by side on this machine (``sph study``).

The service runs the same members as jobs (``POST /api/v1/studies``) with the same metrics.
"""

from engine.study.members import Member, expand, member_label, validate_members
from engine.study.metrics import COLUMNS, MetricError, measure, measure_folder, report_figures
from engine.study.spec import StudySpec
from engine.study.table import build_table, csv_text, markdown, member_row, plot_png

__all__ = ["COLUMNS", "Member", "MetricError", "StudySpec", "build_table", "csv_text",
           "expand", "markdown", "measure", "member_label", "member_row", "plot_png",
           "measure_folder", "report_figures", "validate_members"]
