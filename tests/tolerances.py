"""Every numerical tolerance of the test suite, each with its reason."""

# ---------------------------------------------------------------- codegen / derivatives

# ---------------------------------------------------------------- simulation

# Reference simulator vs batched engine: the issue asks for agreement to 1e-12.
# Both evaluate the same floating-point operations on the same draws, but the
# batched engine may sum in a different order, so agreement is relative.
ENGINE_VS_REFERENCE_RTOL = 1e-12

# ---------------------------------------------------------------- proof checks
