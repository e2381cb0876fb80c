"""Design studies: many closed loops over axes of parameters, on Dask.

``load_study("seeds-iso-c")`` reads a study file (:mod:`.spec`);
``Study(spec, out).run()`` runs it on an embedded Dask cluster (or an
existing one, or serially), resumable, keeping every finished run
(:mod:`.runner`); :func:`summarize` gives means, 95 % confidence intervals
and paired differences (:mod:`.summary`); :func:`write_study_report` writes
the tables and pictures (:mod:`.report`).
"""

from scenarios.study.report import write_study_report
from scenarios.study.runner import EXECUTORS, Study, StudyInterrupted, StudyRun
from scenarios.study.spec import Axis, StudyError, StudySpec
from scenarios.study.study_file import available_studies, load_study, study_from_dict
from scenarios.study.summary import headline, summarize

__all__ = [
    "EXECUTORS",
    "Axis",
    "Study",
    "StudyError",
    "StudyInterrupted",
    "StudyRun",
    "StudySpec",
    "available_studies",
    "headline",
    "load_study",
    "study_from_dict",
    "summarize",
    "write_study_report",
]
