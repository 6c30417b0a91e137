# Top-level config of `python -m pipeline`. Pick a study with study=<name>; every value can be
# overridden on the command line (e.g. solver.kept_periods=200, executor=distributed
# executor.address=tcp://host:8786). Schema and checks: pipeline/config.py.
defaults:
  - pipeline_schema
  - _self_
  - model: sdof
  # a real pair behind the dimensionless model (conf/gear/): its scales and flash temperature
  - gear: null
  - solver: rk4
  - executor: local
  - study: quickstart
  - override hydra/job_logging: stdout

# all: compute pending chunks, then draw figures and the report; run: compute only; plot: figures
# and report only; report: the report (report.html) from the store alone, its figures drawn where
# they are not current; verify: check the store against its done records and this config
stage: all
# stores go to <results_root>/<study.name>/store.zarr, figures next to them
results_root: results
# target number of grid points per chunk (one chunk = one Dask task = one store region);
# an existing store keeps the chunking it was made with
chunk_points: 4096
progress: true
# a store whose finished chunks were computed by other physics or numerics code (gearmodels/,
# pipeline/plan.py, grid.py, tasks.py) is refused on resume; true mixes them, recorded per chunk
resume_with_changed_code: false

study:
  # the contact metrics of every grid point, for every contact the model declares (Model.contacts;
  # gearmodels/analysis/metrics.py): dlc, dc1, tsi, onsets and impact velocities per flank, static_force
  # and the per-period force_max, force_min, over the dimension contact; true needs a model with contacts
  metrics: false
  # adaptive refinement after the base grid (README "Adaptive refinement", pipeline/refine.py): off
  # while study.refine.axis is null; e.g. +study.refine.axis=frequency study.refine.max_level=5
  refine:
    axis: null

# per-point nonlinear analyses, off unless a study asks (docs/models.md: "Lyapunov exponents",
# "Motion classification"); stored as lyapunov, lyapunov_per_period, zero_one_K and motion
analysis:
  lyapunov: false
  # period, quasi-periodic, chaotic, diverged per point; needs lyapunov and solver.kept_periods >= 1000
  classify: false
  # transient_periods (100: from the state the records end in, on their attractor, periods for the
  # tangent vectors to settle), averaging_periods (1000) and renormalize_every (1) are declared,
  # with their ranges, in gearmodels/settings.py
  lyapunov_tol: 2.0e-3        # |lambda_1| <= tol (per unit tau) counts as zero
  zero_one_threshold: 0.5     # the 0-1 test's K above it counts as chaotic
  zero_one_frequencies: 32    # random c in (pi/5, 4 pi/5), median K
  zero_one_seed: 0

hydra:
  job_logging:
    version: 1
    formatters:
      simple:
        format: "[%(asctime)s] %(message)s"
        datefmt: "%H:%M:%S"
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: WARNING
      handlers: [console]
    loggers:
      pipeline:
        level: INFO
      distributed:
        level: WARNING
    disable_existing_loggers: false
  run:
    dir: .
  # -m (multirun): each job runs as its own study, <study.name>--<its overrides> (pipeline/multirun.py);
  # Hydra's record of the sweep (multirun.yaml) goes beside the stores, under a name no study can have
  sweep:
    dir: ${results_root}/_multirun
    subdir: .
  output_subdir: null
  job:
    chdir: false
  help:
    app_name: gearsweep
    header: |
      gearsweep: config-driven parameter studies of nonlinear spur-gear dynamics.
      Runs a study (a labelled grid of model and solver parameters) on Dask, stores the
      results in results/<study>/store.zarr and draws figures in results/<study>/figures/.
      Usage: gearsweep study=<name> [key=value ...]   (or: python -m pipeline ...)
    footer: |
      Examples:
        gearsweep                                            # the quickstart study
        gearsweep study=seed003_sdof_frequency               # seed 003's grid on the SDOF model
        gearsweep study=quickstart stage=plot                # redraw the figures only
        gearsweep study=quickstart stage=report              # results/quickstart/report.html from the store
        gearsweep --cfg job study=quickstart                 # show the composed config
        gearsweep hydra.searchpath=[file:///home/me/my_confs] study=my_study   # your own studies
        gearsweep -m model.params.b=0.5,1.0                  # one store per job: quickstart--model.params.b_0.5, ...
