"""learch-nav: multi-step Learning to Search for navigation among moving agents.

Yu & Wang, "Multi-Step Learning to Search for Dynamic Environment Navigation", JISE 30, 2014.
The library (world, scenarios, demonstrator, features, learner, evaluation) never imports viser;
the browser app lives in the separate ``app`` package.
"""

__version__ = "0.1.0"
