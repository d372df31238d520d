"""Training tests run torch with one intra-op thread (as the workers do): on a busy 2-core machine more threads
only contend and slow small convolutions down by an order of magnitude."""

import torch

torch.set_num_threads(1)
