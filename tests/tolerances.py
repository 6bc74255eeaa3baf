"""Every numerical tolerance of the test suite, each with its reason."""

# ---------------------------------------------------------------- codegen / derivatives

# Compiled numpy vs sympy evalf (30 digits) of the same expression: float64 rounding
# through a depth-<=3 expression tree (and the cse'd/line-by-line evaluation order)
# costs a few ulps per operation, relative to the magnitude of the values involved.
COMPILED_VS_SYMPY_RTOL = 1e-10

# Hand-written numpy cost of a built-in task vs its compiled sympy expression: the
# same formula with products and sums taken in a different order (<= 36 factors).
BUILTIN_VS_COMPILED_RTOL = 1e-12

# A family's closed-form cost / gradient / Hessian (float64 numpy) vs its sympy J evaluated
# exactly (``expr.xreplace`` at the same float point, evalf to 30 digits): only the float
# formula's own rounding, relative to the largest |value| (gradient entries are differences
# that can cancel).  Measured <= 1e-15 for every built-in family at N <= 3; x1000 margin.
CLOSED_FORM_VS_EXACT_RTOL = 1e-12

# Central finite differences with step FD_STEP * (1 + |x|) (Richardson-extrapolated over
# h and h/2 in test_codegen, so there the h^2 term cancels: 46656 x^4 at 0 broke the plain
# difference). Plain differences (test_tasks): truncation error
# ~ h^2 |f'''| / 6 and rounding ~ eps |f| / h, both below 1e-6 of the scale
# (1 + max |value|) for the smooth test expressions on [-2, 2] and for eq. (6) at
# separated points; FD_RTOL leaves a margin of 10-100.
FD_STEP = 1e-5
FD_RTOL = 1e-5

# A compiled function on a batch vs on one row of it: numpy's vectorised inner loops
# (SIMD sqrt/pow/sum on contiguous arrays) may round a last bit differently from the
# scalar path, so the two agree to a few ulps, not bit for bit.
BATCH_VS_SINGLE_RTOL = 1e-14

# ---------------------------------------------------------------- gains / perturbations

# ExpressionSchedule (sympy -> lambdify, exact rationals like 21/10) vs PairedPowerLaw
# (2.1 / base**1.55): the same real number, but the two evaluate it with different
# float operations (21/10 vs 2.1, operation order), a few ulps apart.
EXPRESSION_VS_POWER_LAW_RTOL = 1e-13

# Sample means of symmetric perturbations: |mean| <= SIGMAS * std / sqrt(M). Six
# standard errors makes a false failure (about 2e-9 per test) practically impossible.
SAMPLE_MEAN_SIGMAS = 6.0

# C5's exact inverse moments vs scipy.integrate.quad of the density: quad's default
# tolerance is about 1.5e-8 relative; 1e-7 leaves room for its error estimate.
INVERSE_MOMENT_QUAD_RTOL = 1e-7

# Table 1's sum of a(k) = 2*a0*zeta(ap, 1+av) vs a direct partial sum plus the integral
# tail bounds: the tail estimate brackets the sum, its bracket is below 1e-9 relative here.
SUM_A_ZETA_RTOL = 1e-8

# ---------------------------------------------------------------- conditions C1-C3

# A rigorous omega_0 from interval arithmetic is an upper bound, never below the true
# sup of the Hessian norm; it may exceed it by the enclosure's overestimation, which
# for the one-variable polynomials tested (x**4 on [-1, 1]: entries 12 x^2) is nil,
# and for sums of monomials at most the triangle-inequality slack, a factor <= 4 here.
INTERVAL_BOUND_SLACK = 4.0

# ---------------------------------------------------------------- simulation

# Reference simulator vs batched engine: the issue asks for agreement to 1e-12.
# Both evaluate the same floating-point operations on the same draws, but the
# batched engine may sum in a different order, so agreement is relative.
ENGINE_VS_REFERENCE_RTOL = 1e-12

# Absolute slack of that comparison, as a fraction of the largest |value| of the
# trajectory: a coordinate that cancels to near 0 (x_i crossing its target) keeps
# only the absolute accuracy of the numbers it was computed from.
ENGINE_VS_REFERENCE_ATOL_SCALE = 1e-12

# gamma(d) recovered from positions, -(x(k+1) - x(k)) - (x(k) - x(k-1)) at odd k,
# loses digits to cancellation: each difference carries ~ulp(|x|) of rounding, so
# the bound ||gamma||_inf <= e is checked up to a few ulps of the largest |x|.
GAMMA_FROM_POSITIONS_ULPS = 8.0

# bcast.paper_repro.guesses (batched over runs) vs a literal scalar loop of the same guess: the same
# operations per element in the same order, but J of the batch and of one state may sum in a
# different order (see BATCH_VS_SINGLE_RTOL), so the positions agree to a few ulps, not bit for bit.
GUESS_VS_LITERAL_RTOL = 1e-12

# ---------------------------------------------------------------- proof checks

# bcast.proofs_checks.trace.trace vs bcast.sim.reference: the trace runs the controllers' own step
# (the engine's arithmetic) on the reference's draws; the two evaluate the same
# float operations in the same order, so they agree to the last bit in practice.  A
# relative slack of a few ulps guards against a reordered sum in either.
PROOF_TRACE_VS_REFERENCE_RTOL = 1e-12

# Two float evaluations of one real identity (gamma(d) = ahat (Delta J/c) beta^-1 etc.)
# go through a handful of roundings each: a few ulps, with margin.
PROOF_IDENTITY_RTOL = 1e-12

# ---------------------------------------------------------------- repro

# The paper prints its improvement as "approximately 32%", i.e. rounded to a
# whole percent: 1 - 945.7/1390.7 must lie within half a percent of 0.32.
REPRO_PAPER_PERCENT_ROUNDING = 0.005

# bcast.paper_repro.config.CHOICES says a local minimiser of the role-assignment J
# found from the targets lies "within 3" of them; the check allows no slack
# beyond that printed 3 (it is a claim in the report, not a fit).
REPRO_MINIMISER_OFFSET_BOUND = 3.0

# The plain Python loop of the bench vs the engine's convergence times (two-sample KS
# test, 150 vs 400 runs, fixed seeds so the outcome is fixed): a level of 1e-3 leaves
# the correct loop (p about 0.7 here) far inside, while the planted bugs give p < 1e-6.
PLAIN_LOOP_KS_ALPHA = 1e-3
