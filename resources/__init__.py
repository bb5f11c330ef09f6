"""The meshes CurlSculpt ships (tools and targets), as package data; see NOTICE.md."""
