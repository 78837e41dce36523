# The shipped SANM rates without the bounded-adaptation remedy (issue 20's "without the
# remedy"): layer it after stable.yaml, e.g. `sanm:stable+no_remedy` in long_runs and sweeps.
/**:
  ros__parameters:
    sanm:
      robust:
        kind: "none"
