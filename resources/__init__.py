"""What CurlSculpt ships as package data: the meshes (tools, targets, the Table 1 stand-ins; see
NOTICE.md) and, in ``scenes/``, every built-in scene as a scene file (docs/scene_files.md)."""
