"""What the syntheses share: the ride cost, the design plant, the road as a disturbance,
the linear ride estimate and the payload range as an uncertainty."""
