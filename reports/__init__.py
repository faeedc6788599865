"""Report generator comparing the analytic method with the MuJoCo Monte Carlo ensemble."""
