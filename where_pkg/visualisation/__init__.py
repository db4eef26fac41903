"""Pictures of the PSN: the top-view image of the fused people (top_view)."""
