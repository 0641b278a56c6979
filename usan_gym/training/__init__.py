"""Training loops: Stable-Baselines3 baselines, the visual context CNN and the formation SVM."""
