"""Drake LeafSystems that wrap the numpy core: ``DMPSystem`` (one DMP per arm, its pose output),
``PoseDMPSystem`` (a pose DMP: position and orientation on one phase),
``CouplingSystem`` with its force sources, and ``ILCMemorySystem`` (the learned coupling over the
phase). They import Drake; the core in ``coupled_dmp.controllers`` does not."""
