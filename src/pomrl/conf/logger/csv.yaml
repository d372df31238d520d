# metrics: <run_dir>/metrics.csv only (always written)
backend: csv              # csv | tensorboard
