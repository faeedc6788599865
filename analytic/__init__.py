"""Frequency-domain method of the paper (Eqs. 11-17): pure numpy/scipy, no MuJoCo.

Modules: :mod:`~analytic.params` (Table 1), :mod:`~analytic.system` (Eq. 11),
:mod:`~analytic.modes`, :mod:`~analytic.spectra` (PSD conventions), :mod:`~analytic.frf`
(Eqs. 12-15), :mod:`~analytic.meansquare` (Eqs. 16-17), :mod:`~analytic.sweep`,
:mod:`~analytic.iso1328` and :mod:`~analytic.quality`.  Import what you need from them;
this package file stays empty of imports so the CLI starts fast.
"""
