"""The generators behind the book's chapters: each returns data, the chapters plot it.

Reproducing the paper: :mod:`~tetherlib.studies.paper` (its configurations and printed
numbers), :mod:`~tetherlib.studies.dimensional_trends` (Section IV, Table 1),
:mod:`~tetherlib.studies.attitude_symmetry`, :mod:`~tetherlib.studies.ode45` and
:mod:`~tetherlib.studies.ad_offset` (chapter 02), :mod:`~tetherlib.studies.nondimensional`
(Section V), :mod:`~tetherlib.studies.case_studies` (Section VI).

Beyond it: :mod:`~tetherlib.studies.tolerance`, :mod:`~tetherlib.studies.stop_detection`,
:mod:`~tetherlib.studies.attitude_step`, :mod:`~tetherlib.studies.initial_length` (with
:mod:`~tetherlib.studies.settings`: chapter 07), :mod:`~tetherlib.studies.friction`,
:mod:`~tetherlib.studies.dispersion`, :mod:`~tetherlib.studies.explorer`,
:mod:`~tetherlib.studies.full_physics` (exact gravity and REBOUND: chapter 11); and
:mod:`~tetherlib.studies.chapters`, the checks of every chapter's papermill parameters.

Studies import the library and the kernels; nothing below imports a study.
"""
