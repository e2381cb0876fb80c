"""The truck at rest, analysed: linearisation, modes, frequency responses, .mat export."""

from suspension.analysis.linearization import linearize
from suspension.analysis.mat_export import export_mat, load_mat
from suspension.analysis.modes import Mode, modes

__all__ = ["Mode", "export_mat", "linearize", "load_mat", "modes"]
