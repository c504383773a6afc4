"""The generators behind the book's chapters: each returns data, the chapters plot it.

This package is the book's, not the library's: it lives beside the chapters (``book/studies``), is
imported by them as ``studies`` (their working directory is ``book/``) and by the tests (pytest's
``pythonpath``), and is not part of the ``tetherlib`` wheel.

Reproducing the paper: :mod:`~studies.paper` (its configurations and printed
numbers), :mod:`~studies.dimensional_trends` (Section IV, Table 1),
:mod:`~studies.attitude_symmetry`, :mod:`~studies.ode45` and
:mod:`~studies.ad_offset` (chapter 02), :mod:`~studies.nondimensional`
(Section V), :mod:`~studies.case_studies` (Section VI).

Beyond it: :mod:`~studies.tolerance`, :mod:`~studies.stop_detection`,
:mod:`~studies.attitude_step`, :mod:`~studies.initial_length` (with
:mod:`~studies.settings`: chapter 07), :mod:`~studies.friction`,
:mod:`~studies.dispersion`, :mod:`~studies.duration`,
:mod:`~studies.full_physics` and :mod:`~studies.rebound_force` (exact gravity and REBOUND: chapter 11),
:mod:`~studies.elastic_tether` and :mod:`~studies.tether_mass` (chapter 13),
:mod:`~studies.eccentric_orbit` (chapter 14); and
:mod:`~studies.chapters`, the checks of every chapter's papermill parameters.
The explorer of chapter 05 is a user feature of the library: :mod:`tetherlib.explorer`.

Studies import ``tetherlib`` (the library and its kernels) and one another; nothing in ``tetherlib``
imports a study.
"""
