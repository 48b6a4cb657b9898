"""The patient: limb models that the robots move, healthy or impaired."""
