"""cartilage_contact: biphasic (u-w-p) large-deformation contact of articular cartilage on DOLFINx 0.9.

Units, everywhere in the project: length mm, force N, stress and pressure MPa (= N/mm^2), time s,
permeability mm^4/(N s) (= mm^2/(MPa s)), relative fluid flux mm/s.
"""

__version__ = "0.1.0"
