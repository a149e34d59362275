# The sweep of docs/sweep.md: N = 1 against N = 5 on the held-out variants of complex.
# Run it with:  learch-nav sweep benchmarks/sweep_example.yaml --out sweep-out [--jobs 2]
train: [complex]
test: [complex-heldout-agents, complex-heldout-waypoints]
demos: 4
steps: [1, 5]
seeds: [0, 1]
episodes: 3
