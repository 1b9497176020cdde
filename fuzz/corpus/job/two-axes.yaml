samples: 5
sample_time: 0.01
axes:
  - name: joint1
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: adaptive
    zeta: 1000
    weight_filter: {order: 2, cutoff: 0.2}
    r_n: 5.0e-5
  - name: joint2
    algorithm: traditional
    l_filter: {gain: 0.9, shift: 1}
