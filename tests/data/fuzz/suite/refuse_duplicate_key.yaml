trials: 1
trials: 2
scenarios: [a.yaml]
