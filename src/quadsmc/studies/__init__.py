"""Studies made of many runs: the comparison of controllers (`quadsmc.studies.comparison`),
tuning (`quadsmc.studies.tuning`), Monte Carlo (`quadsmc.studies.montecarlo` and its fast
path `quadsmc.studies.mc_fast`) and the paper's claims (`quadsmc.studies.claims`)."""
