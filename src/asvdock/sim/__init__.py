"""The learning phases and the batched simulator: phase files, observation features, reward terms, starts,
and N vessels stepped together."""
