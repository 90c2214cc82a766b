"""The paper's reported numbers (Deichler et al. 2023), shown beside ours in reports. Their data is
motion capture we do not have; ours is synthetic, so these are reference points, not targets to match."""

GRID_MEAN_ACCURACY = {  # objective evaluation, mean raw r_pt over the 1000-point grid (text of §Results)
    "amp_pfnn_8": 0.62, "amp_base": 0.59, "amp_no_runtime": 0.56, "moglow": 0.46,
}
SPEARMAN_KDE = {  # Table: Spearman r between KDE density and accuracy, p-value
    "gt_nn": (-0.118, "<0.001"), "moglow": (0.718, "<0.001"), "amp_no_runtime": (-0.020, "0.532"),
    "amp_base": (-0.128, "<0.001"), "amp_pfnn_1": (-0.043, "0.176"), "amp_pfnn_3": (0.149, "<0.001"),
    "amp_pfnn_8": (-0.135, "<0.001"),
}
REFERENTIAL_VR = {  # VR perceptual test (39 participants): mean ± sd, across / side-by-side
    "gt_nn": ((0.84, 0.37), (0.88, 0.33)), "moglow": ((0.50, 0.50), (0.39, 0.49)),
    "amp_base": ((0.83, 0.38), (0.84, 0.37)), "amp_pfnn_8": ((0.96, 0.20), (0.95, 0.22)),
}
SCOTT_BANDWIDTH = (0.80, 0.36, 0.35)  # per-axis KDE bandwidth of the paper's training targets, m
REFERENTIAL_OVERALL = {  # VR perceptual test, stage 2: referential accuracy over both positions (text of §Results)
    "amp_pfnn_8": 0.955, "gt_nn": 0.856, "amp_base": 0.830, "moglow": 0.459,
}
NATURALNESS_MOS = {  # VR perceptual test, stage 1: naturalness MOS on 1–5 (text of §Results)
    "amp_pfnn_8": 3.57, "gt_nn": 4.01, "amp_base": 2.93, "moglow": 2.61,
}
VR_PARTICIPANTS = 39
VR_REFERENTIAL_TRIALS = 10
"""Stage-2 trials per participant and system (the paper's design; ours by default too)."""
PAPER_SYSTEMS = ("amp_pfnn_8", "amp_base", "gt_nn", "moglow")
"""The systems of the paper's perceptual study."""
