"""HMD-NeMo in PyTorch: the reference model nemo's Rust inference reproduces."""
