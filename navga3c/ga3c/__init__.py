"""GA3C (Babaeizadeh et al.) around one shared NavGA3C network: agents, predictors, trainers (paper Fig. 2)."""
