"""Train an agent: ``python experiment/train.py algorithm=sac env=FetchReach [key=value ...]``.

A thin shim over the package's entry point (``python -m ideas.train``, or the ``ideas-train`` command); ``--help``
lists the config groups and keys; ``mpirun -np N python experiment/train.py ...`` runs N workers.
"""

from ideas.train import main

if __name__ == "__main__":
    main()
