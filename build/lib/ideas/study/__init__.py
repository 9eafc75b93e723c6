"""Multi-seed studies: declared configurations × environments × seeds, run through Hydra, reported from MLflow."""
