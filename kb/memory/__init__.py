"""Object memory: where a known object is now, and finding known objects by description."""
