"""Monte Carlo ensembles: tip-off dispersions and random streams, ensemble statistics.

The conventions are stated in ``docs/models.md#monte-carlo-conventions``.

``dispersions`` draws the initial conditions of realisation ``i`` from ``(seed, stream, i)``
alone; ``statistics`` turns per-realisation results into the reported numbers (empirical CDF
with DKW band, sup distance to an analytic law on α < 180°, quantile and Clopper–Pearson
intervals). The chunked, vmapped runner lives in ``ensemble``, the run's driver (checkpoints, executor, in memory
or in the chunk store) in ``driver`` and ``chunk_store``.
"""

from aerostab.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    globals(),
    {
        "aerostab.montecarlo.dispersions": (
            "RATE_FRAMES",
            "STREAMS",
            "AbstractRateDispersion",
            "AngleDispersion",
            "FixedRates",
            "MagnitudeRates",
            "NormalRates",
            "RayleighRates",
            "TipOff",
            "UniformRates",
            "realisation_key",
            "realisation_keys",
            "sample_batch",
            "stream_key",
        ),
        "aerostab.montecarlo.checkpoints": (
            "CheckpointMismatchError",
            "model_fingerprint",
        ),
        "aerostab.montecarlo.chunk_store": ("EnsembleStore",),
        "aerostab.montecarlo.driver": (
            "EnsembleResult",
            "run_ensemble",
            "run_ensemble_stored",
        ),
        "aerostab.montecarlo.ensemble": (
            "choose_chunk_size",
            "run_realisations",
        ),
        "aerostab.montecarlo.statistics": (
            "beta_quantile",
            "binomial_cdf",
            "clopper_pearson",
            "dkw_band",
            "empirical_cdf",
            "empirical_cdf_band",
            "kolmogorov_survival",
            "ks_two_sample",
            "probability_below",
            "quantile_order_statistics",
            "quantiles_with_ci",
            "regularized_incomplete_beta",
            "sup_distance_below",
            "tumbling_fraction",
        ),
    },
)
