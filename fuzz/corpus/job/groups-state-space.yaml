samples: 6
axes:
  - name: a
  - name: b
groups:
  - name: g
    axes: [b, a]
    model: {A: [[0.5, 0.2], [0, 0.7]], B: [[1, 0], [0, 1]], C: [[0.2, 0], [0, 0.15]], D: [[0, 0.02], [0, 0]]}
    algorithm: inverse
    gain: 0.5
    q_filter: {order: 2, cutoff: 0.4}
