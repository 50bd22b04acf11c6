"""The paper's Section 4 cases as bags, spectra and a report (``shaft-ros cases``).

``catalog`` defines the cases and what the paper says about each, ``record`` simulates them into bags,
``orders`` analyses the bags, ``report`` writes the Markdown and ``pipeline.generate`` does it all.
"""
