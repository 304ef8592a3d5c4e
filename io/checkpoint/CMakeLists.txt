# igev_checkpoint: PyTorch checkpoint (zip + pickle) reader, standard library only.
