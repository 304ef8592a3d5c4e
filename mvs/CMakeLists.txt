# mvs
