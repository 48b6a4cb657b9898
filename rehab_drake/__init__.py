"""rehab_drake: Drake systems-diagram models of robot-assisted rehabilitation.

Controllers of four published rehabilitation studies as Drake ``LeafSystem`` s
(``rehab_drake.systems``), their offline fitting (``rehab_drake.learning``),
closed-chain robot models (``rehab_drake.models``), patient limbs
(``rehab_drake.limbs``), experiment diagrams (``rehab_drake.diagrams``) and
figures (``rehab_drake.analysis``).
"""

__version__ = "0.1.0"
