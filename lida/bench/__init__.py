"""`lida bench`: what the distributed mind costs (speed, the floor under it), how reliably it runs,
whether its recordings survive load, and how it stands a flood."""
