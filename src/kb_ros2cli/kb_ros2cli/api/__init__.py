"""What the verbs share: tool plumbing, graph queries, service clients, messages as text."""
