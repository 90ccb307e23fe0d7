"""Test tolerances, each with its unit and reason."""

# m and m/s: closed-form phase curves and Brent's method to 1e-14 m; the quadratic of the
# reference loses a few digits to cancellation
EXACT = 1e-9
# quintic end conditions (Eqs. 19-23): position, velocity and acceleration met to round-off
QUINTIC = 1e-9
# spectral blend arcs against a DOP853 solve at rtol 1e-13
SPECTRAL = 1e-10
# trajectory samples: a 1 ms grid; the C1 check compares a finite difference of x with xdot
FD_VELOCITY = 5e-3  # m/s, |(x[i+1]-x[i])/dt - (v[i]+v[i+1])/2| <= |xddd| dt^2 / 12 + roundoff
