library: /dev/zero
gmm_model: m.json
