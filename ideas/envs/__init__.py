"""Goal-conditioned environments by name, and the one factory that builds them."""
