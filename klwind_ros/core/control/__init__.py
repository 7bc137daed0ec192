"""Latent KL control: the backward pass, the online executor, the controller and its config."""
