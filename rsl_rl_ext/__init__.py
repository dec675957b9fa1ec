"""Extensions to rsl-rl 5.5 for legged_ladder: runners that checkpoint env state (curricula), and later
IPO and the belief-encoder student. Never imports legged_ladder."""
