"""Building blocks shared by the package's algorithms."""
