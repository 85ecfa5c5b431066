# The defench run` with no arguments, the README's main command)Ï single
, or the nst the oracle (the
# truth): the same seeded scenes for both, sh summary.md pairs them (McNema,).
planners: [gmm_handles, oracle]
scenardddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddi