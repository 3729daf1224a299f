"""The physics-based synthetic pedestrian generator (motion, device placement, phone sensor errors),
written in the RoNIN layout so the default pipeline reads it like a public dataset."""
