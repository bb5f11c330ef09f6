"""CurlSculpt application layer: the command line and the Qt GUI."""
