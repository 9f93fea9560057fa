# Source-tree runs (`python3 -m pytest python/tests` without installing the package): load the
# package's pytest plugin. An installed package registers it by its entry point under the same
# name, so this is then a no-op.
pytest_plugins = ["crane_hil.testing"]
