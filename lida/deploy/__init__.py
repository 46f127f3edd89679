"""A mind over several machines: the Zenoh router with access control generated from mind.toml,
and the secure profile's certificates."""
