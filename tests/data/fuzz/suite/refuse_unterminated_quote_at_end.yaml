scenarios: [a.yaml]
name: "x
