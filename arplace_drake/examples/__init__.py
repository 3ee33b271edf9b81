"""Examples to copy: the ARPLACE systems in a diagram of your own (``python -m arplace_drake.examples.embed``)."""
