samples: 6
axes:
  - name: j1
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
  - name: j2
    u_max: 0.5
  - name: j3
groups:
  - name: arm
    axes: [j3, j2]
    model:
      transfer: [[{num: [0.0, 0.1], den: [1.0, -0.9]}, {num: [0.0, 0.02], den: [1.0, -0.8]}],
                 [{num: [0.0, 0.03]}, {num: [0.0, 0.12], den: [1.0, -0.85]}]]
    algorithm: adaptive
    gain_structure: per_output
    r_n: [5.0e-5, 8.0e-5]
    weight_filter: {order: 2, cutoff: 0.2}
