"""CurlSculpt engine: curl-field, volume-preserving deformation of closed meshes.

This package never imports Qt or pyvista (``tests/test_import_contract.py``
enforces it): everything here runs headless on numpy arrays.
"""
