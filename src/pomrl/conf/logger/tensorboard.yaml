# metrics: <run_dir>/metrics.csv plus torchrl's TensorboardLogger under <run_dir>/tb (needs the tensorboard package)
backend: tensorboard      # csv | tensorboard
