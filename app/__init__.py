"""CurlSculpt application layer: command line and (later) the Qt GUI."""
