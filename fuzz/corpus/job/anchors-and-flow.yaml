samples: &n 5
sample_time: 1.0e-3
axes: [{name: "a b", model: {num: [0, 0.1], den: [1, -0.9]}, algorithm: fixed_gain, kappa: 0.5, q_filter: {order: 1, cutoff: 0.5}, u_max: 1, du_max: 0.5}]
