"""Reference generators for the nsr verification suite (see ../README.md)."""
