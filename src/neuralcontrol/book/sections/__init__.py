"""Book helpers, one module per paper section: the experiment's pieces assembled from the library,
so each notebook holds only its parameters, one call that solves, one that plots, and its checks."""
