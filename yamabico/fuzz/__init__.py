"""Property-based fuzzing of the RCS kernel: generated machines, audits, counterexamples.

Hypothesis generates whole machines (:mod:`~yamabico.fuzz.strategies`) whose
programs are data (:mod:`~yamabico.fuzz.ops`) in a scenario form of their own
(:mod:`~yamabico.fuzz.scenario`), drawn compactly (:mod:`~yamabico.fuzz.blueprint`);
a campaign (:mod:`~yamabico.fuzz.campaign`) runs each in memory within an event
budget (:mod:`~yamabico.fuzz.budget`), audits it with the verifier, compares it
with a reference model of the whole machine (:mod:`~yamabico.fuzz.machine_model`)
and reports the kernel situations it never produced
(:mod:`~yamabico.fuzz.situations`); a failure is shrunk and written
as a self-contained log (:mod:`~yamabico.fuzz.counterexample`) that
:mod:`~yamabico.fuzz.reproduce` re-runs event by event::

    from yamabico.fuzz.campaign import CampaignConfig, run_campaign
    result = run_campaign(CampaignConfig(examples=500, seed=7))
    assert result.ok, result.failure and result.failure.reasons

The package imports nothing itself, so that ``yamabico reproduce`` and the
command line start without loading Hypothesis.
"""
