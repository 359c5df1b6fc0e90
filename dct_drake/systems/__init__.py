"""Drake LeafSystems: thin adapters over the numpy core."""
