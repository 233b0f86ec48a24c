"""Results of finished runs: the comparison with argmin (:mod:`.comparison`), its statistics
(:mod:`.bootstrap`), its offline replay of the oracle's decisions (:mod:`.offline_decisions`), its
markdown (:mod:`.comparison_report`) and figure (:mod:`.comparison_plot`), learning curves
(:mod:`.learning_curves`), gait maps (:mod:`.gait_map`), and a shipped model's directory and card
(:mod:`.model_card`)."""
