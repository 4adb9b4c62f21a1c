"""What a backend's recording says: pose similarity, joint limits, self-collisions and balance
(:mod:`.recording`), and where the engines agree (:mod:`.agreement`). Pure functions."""
