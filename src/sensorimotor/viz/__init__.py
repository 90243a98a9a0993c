"""Pictures and the HTML report. Nothing else in the package imports this subpackage."""

from sensorimotor.viz.report import Figure, Metric, Section, write_report

__all__ = ["Figure", "Metric", "Section", "write_report"]
