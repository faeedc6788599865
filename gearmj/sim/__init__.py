"""The simulation: Monte Carlo plans, the rollout kernel, force models, signals and statistics.

Owns everything between a model and a Monte Carlo figure, in layers that import only
downwards:

* the pieces: error signals (``signals``, ``linesignal``, ``measuredsignal``), streaming
  statistics (``stats``), the integrator's limits and bias (``integrator``, ``bias``,
  ``periodicbias``, ``periodicorbit``; a loaded run's random part on its own sample grid,
  ``samplingbias``, and through its own step maps, ``randomorbit``; ``guards``), mesh forces (``meshforces``, ``backlash``), steady states
  and controls (``steady``, ``control_variate``), intervals and user-facing results
  (``formlaw``: the generalised chi-square's CDF; ``intervals``, ``results``);
* the configurations (``config``) and the kernel's frozen data (``plan``: the picklable
  plan, a group's result, the raw run);
* the kernel: error and output streams (``streams``), force strategies and the per-process
  model cache (``strategies``), and ``kernel.simulate_group``;
* the join of groups into runs (``runs``) and the executor protocol with the in-process
  executor and ``run_plans`` (``runner``);
* the front-ends that check a user's inputs into plans and run them: ``ensemble`` (the one
  linear-error plan, stationary or production, of a train or the packaged pair),
  ``loadedmeshes`` (the one loaded plan, of a train or the packaged pair) with ``loaded`` (its
  front-end for the pair at a ``LoadedConfig``) and ``loadedstep`` (the loaded step choice),
  ``batchcheck``, ``measured``.

A front-end takes an ``executor`` (any :class:`gearmj.sim.runner.Executor`; default in
process) and never imports :mod:`gearmj.execution`: the command line or the caller picks
where the rollouts run.

May import: :mod:`gearmj.analytic`, :mod:`gearmj.model`, :mod:`gearmj.io`.
"""
