# The wrinkle model (FERI): tracking, curves, masks, ratio images, PCA, SVR.
