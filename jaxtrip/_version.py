"""The package version, in a leaf module (it imports nothing): the modules that record the
version (manifests, resolved configs, sweep fingerprints, ``--version``) read it here rather
than from the package face, and pyproject.toml reads it from here too."""

__version__ = "0.1.0"
