"""Results of finished runs: the comparison with argmin (:mod:`.comparison`) and its figure
(:mod:`.comparison_plot`), learning curves (:mod:`.learning_curves`), and a shipped model's
directory and card (:mod:`.model_card`)."""
