"""mract.report"""
