"""The observed facts: observations encoded against the schema, read back, written, and predictions as uncertain facts."""
