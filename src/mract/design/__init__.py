"""mract.design"""
