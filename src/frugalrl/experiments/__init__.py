"""One module per thesis experiment; each defines EXPERIMENT."""
