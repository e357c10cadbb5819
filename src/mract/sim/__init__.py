"""mract.sim"""
