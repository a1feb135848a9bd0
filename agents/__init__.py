"""SB3 agents on the nonholo environments: training, shipped agents, comparison."""
