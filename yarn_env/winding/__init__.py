"""Winding the yarn onto a spinning bobbin (the first stage of piecing, the paper's Figure 13
a): what the bobbin has wound (:mod:`yarn_env.winding.measure`) and the Gymnasium
environment around it (:mod:`yarn_env.winding.env`, ``yarn_env/YarnWinding-v0``)."""
