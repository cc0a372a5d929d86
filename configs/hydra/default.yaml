# Outputs go to outputs/<experiment>/<date>/<time>/ (multiruns: multirun/<experiment>/<date>/<time>/<job>).
run:
  dir: outputs/${experiment}/${now:%Y-%m-%d}/${now:%H-%M-%S}
sweep:
  dir: multirun/${experiment}/${now:%Y-%m-%d}/${now:%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
# At the end of a multirun, its comparison page (<sweep dir>/report.html); every job writes its own.
callbacks:
  report:
    _target_: inrjax.app.report_callback.MultirunReport
