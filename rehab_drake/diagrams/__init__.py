"""One builder per experiment: ``Make<Experiment>Diagram(scenario, meshcat=None)``."""
